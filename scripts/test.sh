#!/usr/bin/env bash
# Fresh Debian 12 machine to a passing test suite (what CI runs): install, build and run ctest
# with the release preset, then the same suite built with AddressSanitizer + UBSan (preset asan,
# benchmarks off) into build-asan/. Usage: scripts/test.sh [--no-asan]
#   --no-asan  release suite only (the asan stage adds an estimated 20 min on 2 idle cores,
#              cold build and tests; docs/robustness.md has the measurements)
set -euo pipefail
cd "$(dirname "$0")/.."
asan=1
case "${1:-}" in
  --no-asan) asan=0 ;;
  "") ;;
  *) echo "usage: scripts/test.sh [--no-asan]" >&2; exit 2 ;;
esac
scripts/build.sh
ctest --preset release -j2 --timeout 600
[ "$asan" = 1 ] || exit 0
start=$(date +%s)
cmake --preset asan
cmake --build --preset asan
built=$(date +%s)
ctest --preset asan -j2
echo "test.sh: asan build $((built - start)) s, asan tests $(($(date +%s) - built)) s"
