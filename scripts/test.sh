#!/usr/bin/env bash
# Fresh Debian 12 machine to a passing test suite: install, build, run ctest (release preset).
# Usage: scripts/test.sh [--asan]
#   --asan  then the same suite built with AddressSanitizer + UBSan (preset asan, benchmarks off)
#           into build-asan/. Not yet in CI: its build time on a cold 2-core machine is unmeasured
#           (see docs/robustness.md).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --preset release -j2 --timeout 600
[ "${1:-}" = --asan ] || exit 0
start=$(date +%s)
cmake --preset asan
cmake --build --preset asan
built=$(date +%s)
ctest --preset asan -j2
echo "test.sh: asan build $((built - start)) s, asan tests $(($(date +%s) - built)) s"
