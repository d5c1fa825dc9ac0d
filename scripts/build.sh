#!/usr/bin/env bash
# Installs missing Debian packages, then configures and builds omniloc (release preset,
# warnings as errors) into build/. Usage: scripts/build.sh [extra cmake --build args]
# (e.g. `--target omniloc` for the command alone, as scripts/demo.sh does: the tests and
# benchmarks are 10-18 more minutes on a fresh 2-core machine).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release
cmake --build --preset release "$@"
