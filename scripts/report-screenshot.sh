#!/usr/bin/env bash
# Renders a replay report in headless Chromium and writes a PNG of the whole page.
# Usage: scripts/report-screenshot.sh REPORT.html OUT.png [WIDTH [HEIGHT [SCALE]]]
#   WIDTH x HEIGHT: CSS pixels of the page (default 1000 x 4400); SCALE: device pixel ratio
#   (default 1; docs/report.png: 1000 4250 0.65, then posterised to 16 levels per channel).
#   Chromium: Debian's `chromium` (scripts/install-deps.sh --browser). The page loads nothing
#   from the network (it is self-contained), so this also checks that it opens offline.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 REPORT.html OUT.png [WIDTH [HEIGHT]]" >&2; exit 2; }
html=$(realpath "$1")
out=$2
width=${3:-1000}
height=${4:-4400}
scale=${5:-1}
[ -f "$html" ] || { echo "$0: $1: no such file" >&2; exit 2; }
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "$0: chromium not found; install it with scripts/install-deps.sh --browser" >&2; exit 1; }
# --no-sandbox: runs as root in containers; a throw-away profile keeps the user's untouched.
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$profile" \
  --force-device-scale-factor="$scale" \
  --window-size="$width,$height" --screenshot="$out" "file://$html" > /dev/null 2>&1
[ -s "$out" ] || { echo "$0: chromium wrote no screenshot" >&2; exit 1; }
echo "wrote $out"
