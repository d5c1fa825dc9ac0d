#!/usr/bin/env bash
# Fresh Debian 12 machine to a passing test suite: install, build, run ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --preset release -j2 --timeout 600
