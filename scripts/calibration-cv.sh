#!/usr/bin/env bash
# Regenerates the cross-validation tables of docs/calibration-cv.md: every candidate model term
# and option, leave one session out over the four OptiOdom omni4 sessions and train-on-one /
# test-on-the-other over the two omni3 sessions, with `omniloc crossval` (minutes per row).
# Usage: scripts/calibration-cv.sh [BUILD_DIR]   (default build; imports into BUILD_DIR/cv)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
bin=$build/bin/omniloc
dir=$build/cv
scripts/import-optiodom.sh "$bin" "$dir/sessions" > /dev/null
s="$dir/sessions"
omni4=("square=$s/optiodom-omni4-square" "square=$s/optiodom-omni4-square-080920201715"
       "circular=$s/optiodom-omni4-circular-080920201015" "circular=$s/optiodom-omni4-circular-080920201547")
omni3=("square=$s/optiodom-omni3-square-221220201934" "circular=$s/optiodom-omni3-circular-221220201701")
# OptiOdom's held-out figures (OPTIODOM.md), mean 0.0909 m; the omni3 peer is row "peer".
echo "| row | options | omni4 held out 1205 / 1715 / 1015 / 1547 [m] | mean | / OptiOdom | omni4 trained on all 4 [m] | omni3 held out square / circular [m] | mean |"
echo "|---|---|---|---|---|---|---|---|"
row() {
  local name=$1; shift
  local o4 o3
  o4=$("$bin" crossval "${omni4[@]}" "$@" --json "$dir/$name-omni4.json" 2> "$dir/$name-omni4.log")
  o3=$("$bin" crossval "${omni3[@]}" "$@" --json "$dir/$name-omni3.json" 2> "$dir/$name-omni3.log")
  local held4 all4 mean4 held3 mean3
  held4=$(awk '/^optiodom/ {printf "%s%.4f", sep, $2; sep=" / "}' <<<"$o4")
  all4=$(awk '/^optiodom/ {printf "%s%.4f", sep, $3; sep=" / "}' <<<"$o4")
  mean4=$(awk '/^mean over/ {print $8}' <<<"$o4")
  held3=$(awk '/^optiodom/ {printf "%s%.4f", sep, $2; sep=" / "}' <<<"$o3")
  mean3=$(awk '/^mean over/ {print $8}' <<<"$o3")
  printf '| %s | `%s` | %s | %s | %.2f | %s | %s | %s |\n' "$name" "$*" "$held4" "$mean4" \
    "$(awk -v m="$mean4" 'BEGIN {print m / 0.0909}')" "$all4" "$held3" "$mean3"
}
row peer --terms none --positions-only --fix-roller-angle
row rigid --terms none
row offset --terms offset
row reverse --terms reverse
row turning --terms turning
row motion --terms motion
row offset+reverse --terms offset,reverse
row turning+reverse --terms turning,reverse
row motion+reverse --terms motion,reverse
row default --terms auto
row omega0-0.03 --motion-omega0 0.03
row omega0-0.1 --motion-omega0 0.1
row tau-0.2 --motion-tau 0.2
row tau-1 --motion-tau 1
row segment-0.5 --segment 0.5
row positions-only --positions-only
row segments-1s --objective segments --segment 1
echo
echo "Leave one path type out (omni4, --by label):"
"$bin" crossval "${omni4[@]}" --by label 2> /dev/null | awk '/^optiodom|^mean/'
"$bin" crossval "${omni4[@]}" --by label --terms none --positions-only --fix-roller-angle 2> /dev/null | awk '/^optiodom|^mean/'
