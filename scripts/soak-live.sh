#!/usr/bin/env bash
# Soak of `omniloc live` driving a robot over UDP on loopback: scripts/robot-sim.py sends 1 kHz
# encoder datagrams, live drives square:0.5 and then holds the end for the rest of the run
# (commands at 100 Hz all along). Every 10 s the live process's resident memory is sampled.
# Prints the memory table, live's latency summary and the robot's command ages.
# Usage: scripts/soak-live.sh [BUILD_DIR] [SECONDS]   (default build, 600)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
seconds=${2:-600}
out=$(mktemp -d /tmp/omniloc-soak.XXXXXX)
ports=$(python3 -c 'import socket
s=[socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
[x.bind(("127.0.0.1", 0)) for x in s]
print(" ".join(str(x.getsockname()[1]) for x in s))')
read -r enc cmd <<<"$ports"
python3 scripts/robot-sim.py --platform tests/live/platform.yaml --commands-port "$cmd" \
  --encoders "127.0.0.1:$enc" --duration $((seconds + 5)) --truth "$out/truth.json" 2> "$out/robot.err" &
robot=$!
"$build/bin/omniloc" live --camera none --encoders "udp:$enc" --commands "udp:127.0.0.1:$cmd" \
  --platform tests/live/platform.yaml --control square:0.5 --settle $((seconds - 14)) --headless \
  > /dev/null 2> "$out/live.err" &
live=$!
echo "elapsed_s rss_kib" > "$out/rss.txt"
for ((t = 0; t <= seconds; t += 10)); do
  kill -0 "$live" 2>/dev/null || break
  echo "$t $(awk '/VmRSS/ {print $2}' /proc/$live/status)" >> "$out/rss.txt"
  sleep 10
done
wait "$live" && status=0 || status=$?
wait "$robot" || true
cat "$out/rss.txt" | awk 'NR == 1 {next} {if (min == "" || $2 < min) min = $2; if ($2 > max) max = $2; n++; last = $2}
  NR == 2 {first = $2} NR == 4 {at20 = $2}
  END {printf "live RSS: %d samples over %d s; first %d KiB, at 20 s %d KiB, min %d, max %d, last %d KiB\n", n, (n - 1) * 10, first, at20, min, max, last}'
grep -E "latency|stop sent|path done|stopped" "$out/live.err" || true
python3 -c "import json; d = json.load(open('$out/truth.json')); print('robot: %d samples sent, %d commands, command age (robot clock - t of the sample it was computed from) median %.3f ms, p99 %.3f ms' % (d['sent'], d['commands'], d['command_age_ms_median'], d['command_age_ms_p99']))"
echo "live exit $status; files in $out"
