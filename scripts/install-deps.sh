#!/usr/bin/env bash
# Installs the Debian 12 packages omniloc needs, and only those that are missing.
# Usage: scripts/install-deps.sh [--browser]   (as root, or with sudo available)
#   --browser  also Debian's chromium, used only to screenshot report.html (scripts/report-screenshot.sh)
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev
  libopencv-dev
  libmrpt-poses-dev
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libapriltag-dev
  libmrpt-obs-dev libmrpt-bayes-dev
  gnuplot-nox xvfb xauth
  parallel
  python3
)
if [ "${1:-}" = --browser ]; then
  packages+=(chromium fonts-dejavu-core)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} missing package(s): ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -q
"${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
