#!/usr/bin/env bash
# First a simulated 48 s recording (video, encoders, truth) through `omniloc replay --calibrate`
# (tracking, calibration, odometry with slip detection, fusion, metrics, report.html).
# Then the main job on the bundled real data (OptiOdom, two real robots with motion capture):
# import every bundled session, calibrate the omni4 robot on three sessions and dead-reckon the
# fourth (runs 1-4 of 080920201205, held out) with nominal, the authors' and omniloc's
# parameters; then the cross-validation tables of both robots (omni4: leave one session out;
# omni3: train on one session, test on the other), held out beside in-sample.
# Outputs go to build/demo/. Builds the omniloc command only (the tests: scripts/test.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh --target omniloc
bin=build/bin/omniloc
src=data/examples/optiodom-omni4-square
out=build/demo
rm -rf "$out"
mkdir -p "$out"
echo "== simulated recording: omniloc sim --scenario calibration, then omniloc replay --calibrate"
"$bin" sim --scenario calibration --out "$out/sim"
"$bin" replay "$out/sim" --calibrate --robust --out "$out/sim/replay"
report_sim=$(realpath "$out/sim/replay/report.html")

echo
echo "== real OptiOdom sessions (no video): import"
scripts/import-optiodom.sh "$bin" "$out/sessions"
S="$out/sessions"

echo
echo "== omni4: calibrate on sessions 1715, 1015, 1547; dead-reckon the held-out session 1205"
"$bin" calibrate "$S"/optiodom-omni4-square-080920201715/run-* "$S"/optiodom-omni4-circular-080920201015/run-* \
  "$S"/optiodom-omni4-circular-080920201547/run-* --pose-source groundtruth \
  --validate "$S"/optiodom-omni4-square/run-* --out "$out/calib.yaml" 2> "$out/calibrate.log" | sed -n '/held out/,$p'
mkdir -p "$out/runs"
cp -r "$S"/optiodom-omni4-square/run-0* "$out/runs/"
printf '\n%-8s %-10s %14s %16s %14s %18s\n' run params "max pos [m]" "max head [deg]" "ATE rmse [m]" "RPE(1s) rot [deg]"
for run in "$out"/runs/run-0*; do
  name=$(basename "$run")
  for params in nominal authors omniloc; do
    calib=()
    [ "$params" = authors ] && calib=(--calib "$src/authors-calib.yaml")
    [ "$params" = omniloc ] && calib=(--calib "$out/calib.yaml")
    "$bin" replay "$run" --out "$out/$params/$name" "${calib[@]}" > /dev/null 2>&1
    dr=$("$bin" evaluate "$run/groundtruth.tum" "$out/$params/$name/odometry.tum" --align none \
      --json "$out/$params/$name/dead_reckoning.json")
    tum=$("$bin" evaluate "$run/groundtruth.tum" "$out/$params/$name/odometry.tum" --align se2 \
      --json "$out/$params/$name/tum.json")
    printf '%-8s %-10s %14s %16s %14s %18s\n' "$name" "$params" \
      "$(awk '/^ATE position/ {print $NF}' <<<"$dr")" "$(awk '/^heading error/ {print $NF}' <<<"$dr")" \
      "$(awk '/^ATE position/ {print $5}' <<<"$tum")" "$(awk '/^RPE.*rot/ {print $6}' <<<"$tum")"
  done
done
echo
echo "Published (SOURCE.md): nominal max 0.238466 m / 24.057 deg, authors' calibration 0.052558 m / 8.353 deg (max over runs,"
echo "calibrated on these runs); omniloc's calibration here never saw them: $out/calib.yaml"

echo
echo "== omni4: leave one session out (held out), and calibrated on all four (in-sample)"
"$bin" crossval "$S"/optiodom-omni4-* 2> /dev/null | sed '/^calibrated on all sessions/,$d'
echo "OptiOdom (OPTIODOM.md): held out 0.1184 0.1085 0.0916 0.0452 (mean 0.0909); all four 0.1166 0.1053 0.0686 0.0474"
echo
echo "== omni3: train on one session, test on the other"
"$bin" crossval "$S"/optiodom-omni3-* 2> /dev/null | sed '/^calibrated on all sessions/,$d'
echo "Plain least squares on D1..D3, L (the peer's objective): held out 0.2819 (square) 0.2136 (circular)"
echo "Full tables: $bin evaluate $out/runs/run-01/groundtruth.tum $out/nominal/run-01/odometry.tum"
echo "Report of the simulated recording: $report_sim"
echo "Report of real run 1 (nominal): $(realpath "$out/nominal/run-01/report.html")"
