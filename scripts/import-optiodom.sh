#!/usr/bin/env bash
# Imports every bundled OptiOdom session (data/examples/optiodom-omni4-square and the archives
# in data/examples/optiodom/) into OUT/<session>/run-NN dataset folders, one session per folder
# as `omniloc crossval` reads them. Usage: scripts/import-optiodom.sh OMNILOC_BINARY OUT
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OMNILOC_BINARY OUT" >&2; exit 2; }
bin=$1
out=$2
src="$(cd "$(dirname "$0")/.." && pwd)/data/examples"
mkdir -p "$out/raw"
for archive in "$src"/optiodom/*.tar.xz; do
  tar -xJf "$archive" -C "$out/raw"
done
cp -r "$src/optiodom-omni4-square" "$out/raw/"
for dir in "$out"/raw/optiodom-*; do
  session=$(basename "$dir")
  rm -rf "${out:?}/$session"
  "$bin" import optiodom "$dir"/*_run-*.csv --metadata "$dir"/*_metadata.csv --out "$out/$session" > /dev/null
  echo "$session: $(ls -d "$out/$session"/run-* | wc -l) runs"
done
