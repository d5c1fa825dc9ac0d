#!/usr/bin/env bash
# The tables of docs/controller.md: the paper's experiments in closed loop (final position
# error per feedback) and the torque allocations on the uneven floor, the slippery floor and the
# square with the arm's centre of mass off centre (slip time, peak friction utilisation).
# Assumes a release build (scripts/build.sh); outputs go to build/control-tables/.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/bin/omniloc
out=build/control-tables
rm -rf "$out"
mkdir -p "$out"
field() { sed -n "s/.*$1 \([-0-9.]*\).*/\1/p"; }

echo "| scenario | open-loop servos (omniloc sim) | odometry | fused | truth |"
echo "|---|---|---|---|---|"
for s in paper-exp1 paper-exp2; do
  "$bin" sim --scenario "$s" --no-video --out "$out/$s-sim" > /dev/null
  "$bin" replay "$out/$s-sim" --out "$out/$s-sim/odo" > /dev/null 2>&1
  # Final position error of the nominal odometry against the truth (both start at the origin).
  sim=$(paste <(tail -1 "$out/$s-sim/groundtruth.tum") <(tail -1 "$out/$s-sim/odo/odometry.tum") |
    awk '{ printf "%.2f", 1000 * sqrt(($2 - $10)^2 + ($3 - $11)^2) }')
  row="| $s | $sim mm |"
  for fb in odometry fused truth; do
    line=$("$bin" control --scenario "$s" --feedback "$fb" --out "$out/$s-$fb")
    row="$row $(echo "$line" | field 'final error') mm |"
  done
  echo "$row"
done

# Torque allocations: --force-limit shared (the force least-norm admits within the traction
# limit, the same for every allocation: equal-force comparison), then per-allocation (each
# allocation's own largest force within the limit).
for limit in shared per-allocation; do
  echo
  echo "--force-limit $limit:"
  echo
  echo "| scenario | allocation | slip time [s] | peak friction utilisation (true) | planned | tracking rms [mm] | final error [mm] |"
  echo "|---|---|---|---|---|---|---|"
  for s in uneven-floor slippery square+arm-offset; do
    for a in least-norm paper minmax; do
      args=(--scenario "${s%%+*}")
      [ "$s" = square+arm-offset ] && args+=(--config scripts/arm-offset.cfg)
      line=$("$bin" control "${args[@]}" --law torque --allocation "$a" --force-limit "$limit" --feedback fused \
        --out "$out/$s-$a-$limit")
      echo "| $s | $a | $(echo "$line" | field 'slip time') | $(echo "$line" | field 'utilisation') |" \
        "$(echo "$line" | field 'planned') | $(echo "$line" | field 'rms') | $(echo "$line" | field 'final error') |"
    done
  done
done
