#!/usr/bin/env bash
# Installs missing Debian packages, then configures and builds omniloc (release preset,
# warnings as errors) into build/. Usage: scripts/build.sh [extra cmake --build args]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release
cmake --build --preset release "$@"
