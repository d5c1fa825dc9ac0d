#!/usr/bin/env bash
# First a simulated 48 s recording (video, encoders, truth) through `omniloc replay --calibrate`
# (tracking, calibration, odometry with slip detection, fusion, metrics, report.html).
# Then the main job on the bundled real data: import the four OptiOdom runs (real robot, motion
# capture), calibrate the wheels against the motion capture (Ceres), dead-reckon the encoders
# with nominal, the authors' and omniloc's parameters, and score each against the ground
# truth. Outputs go to build/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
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
echo "== real OptiOdom runs (no video)"
"$bin" import optiodom "$src"/080920201205_run-0{1,2,3,4}.csv --metadata "$src"/080920201205_metadata.csv --out "$out/runs"

echo
"$bin" calibrate "$out"/runs/run-0{1,2,3,4} --pose-source groundtruth --segment 20 --stride 1 --robust-scale 0 \
  --out "$out/calib.yaml"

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
echo "Published (SOURCE.md): nominal max 0.238466 m / 24.057 deg, authors' calibration 0.052558 m / 8.353 deg (max over runs)."
echo "omniloc's calibration: $out/calib.yaml"
echo "Full tables: $bin evaluate $out/runs/run-01/groundtruth.tum $out/nominal/run-01/odometry.tum"
echo "Report of the simulated recording: $report_sim"
echo "Report of real run 1 (nominal): $(realpath "$out/nominal/run-01/report.html")"
