#!/usr/bin/env bash
# Fresh Debian 12 machine to a passing test suite: install, build, run ctest; then the same
# suite built with AddressSanitizer + UBSan (preset asan, benchmarks off) into build-asan/.
# Usage: scripts/test.sh [--no-asan]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --preset release -j2 --timeout 600
[ "${1:-}" = --no-asan ] && exit 0
start=$(date +%s)
cmake --preset asan
cmake --build --preset asan
built=$(date +%s)
ctest --preset asan -j2
echo "test.sh: asan build $((built - start)) s, asan tests $(($(date +%s) - built)) s"
