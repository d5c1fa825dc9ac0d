#!/usr/bin/env bash
# Regenerates the cross-validation tables of docs/calibration-cv.md: every candidate model term
# and option, leave one session out over the four OptiOdom omni4 sessions and train-on-one /
# test-on-the-other over the two omni3 sessions, with `omniloc crossval` (about a minute per
# row; 25 minutes in all on the 2-core machine). Defaults unless the row says otherwise.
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
# Last column: the worst held-out ratio to the peer over the six splits of both robots, then the
# mean ratio over the six (the selection criterion of docs/calibration-cv.md).
echo "| row | options | omni4 held out 1205 / 1715 / 1015 / 1547 [m] | mean | / OptiOdom | omni4 trained on all 4 [m] | omni3 held out square / circular [m] | mean | worst / mean ratio to peer |"
echo "|---|---|---|---|---|---|---|---|---|"
peer4=""
peer3=""
row() {
  local name=$1; shift
  local o4 o3
  o4=$("$bin" crossval "${omni4[@]}" "$@" --json "$dir/$name-omni4.json" 2> "$dir/$name-omni4.log")
  o3=$("$bin" crossval "${omni3[@]}" "$@" --json "$dir/$name-omni3.json" 2> "$dir/$name-omni3.log")
  local held4 all4 mean4 held3 mean3
  held4=$(awk '/^optiodom/ {printf "%s%.4f", sep, $2; sep=" / "}' <<<"$o4")
  all4=$(awk '/^optiodom/ {printf "%s%.4f", sep, $3; sep=" / "}' <<<"$o4")
  mean4=$(awk '/^mean over/ {print $7}' <<<"$o4")
  held3=$(awk '/^optiodom/ {printf "%s%.4f", sep, $2; sep=" / "}' <<<"$o3")
  mean3=$(awk '/^mean over/ {print $7}' <<<"$o3")
  local v4 v3
  v4=$(awk '/^optiodom/ {printf "%s ", $2}' <<<"$o4")
  v3=$(awk '/^optiodom/ {printf "%s ", $2}' <<<"$o3")
  [ -z "$peer4" ] && peer4=$v4 && peer3=$v3
  local crit
  crit=$(awk -v a="$v4" -v b="$v3" -v p="$peer4" -v q="$peer3" 'BEGIN {
    n = split(a, x, " "); split(p, px, " "); m = split(b, y, " "); split(q, py, " ")
    worst = 0; s4 = 0; t4 = 0; s3 = 0; t3 = 0
    for (i = 1; i <= n; i++) { r = x[i] / px[i]; if (r > worst) worst = r; s4 += x[i]; t4 += px[i] }
    for (i = 1; i <= m; i++) { r = y[i] / py[i]; if (r > worst) worst = r; s3 += y[i]; t3 += py[i] }
    mean = 0
    for (i = 1; i <= n; i++) mean += x[i] / px[i]
    for (i = 1; i <= m; i++) mean += y[i] / py[i]
    printf "%.3f / %.3f", worst, mean / (n + m) }')
  printf '| %s | `%s` | %s | %s | %.2f | %s | %s | %s | %s |\n' "$name" "$*" "$held4" "$mean4" \
    "$(awk -v m="$mean4" 'BEGIN {print m / 0.0909}')" "$all4" "$held3" "$mean3" "$crit"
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
row tau-0.05 --motion-tau 0.05
row tau-0.2 --motion-tau 0.2
row tau-0.3 --motion-tau 0.3
row tau-0.5 --motion-tau 0.5
row tau-1 --motion-tau 1
row segment-0.5 --segment 0.5
row heading-0 --positions-only
row heading-0.3 --heading-weight 0.3
row heading-0.5 --heading-weight 0.5
row heading-1 --heading-weight 1
row segments-1s --objective segments --segment 1
echo
echo "Leave one path type out (omni4, --by label):"
"$bin" crossval "${omni4[@]}" --by label 2> /dev/null | awk '/^optiodom|^mean/'
"$bin" crossval "${omni4[@]}" --by label --terms none --positions-only --fix-roller-angle 2> /dev/null | awk '/^optiodom|^mean/'
