#!/bin/sh
# omniloc live with its window under a virtual X server (Xvfb): runs the simulated square for
# a few seconds and writes the overlay of the last frame (OpenCV imwrite of the image shown)
# to OUT/live.png, plus a capture of the X display (OUT/screen.png) when ImageMagick's
# `import` is installed. Usage: scripts/live-xvfb.sh [OMNILOC_BINARY] [OUT_DIR]
set -eu
bin=${1:-build/bin/omniloc}
out=${2:-build/live-xvfb}
mkdir -p "$out"
rm -f "$out/live.png" "$out/screen.png"
command -v xvfb-run >/dev/null || { echo "live-xvfb: xvfb-run not installed (scripts/install-deps.sh)" >&2; exit 1; }
xvfb-run -a -s "-screen 0 800x600x24" sh -c '
  "$1" live --camera sim:square --encoders sim --duration "$3" --seed 1 --screenshot "$2/live.png" &
  pid=$!
  if command -v import >/dev/null; then sleep 3; import -window root "$2/screen.png" || true; fi
  wait $pid' sh "$bin" "$out" 4
test -s "$out/live.png" || { echo "live-xvfb: no screenshot written" >&2; exit 1; }
echo "live-xvfb: wrote $out/live.png"
