#!/usr/bin/env bash
# Long fuzzing run of every parser target (tests/fuzz): RUNS mutated inputs each (default
# 10^6), fixed seed, one target after another. Usage:
#   scripts/fuzz.sh [--build DIR] [--runs N] [--seed S] [--max-seconds T] [TARGET...]
# DIR defaults to build-asan (configure with `cmake --preset asan`, build target omniloc_fuzz);
# --max-seconds bounds each target's time (the line printed says how many inputs ran).
# Exit status non-zero on the first bug; its input stays in the scratch folder printed.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-asan runs=1000000 seed=1 max_seconds=0 targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --max-seconds) max_seconds=$2; shift 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=(encoders frames tum platform camera calib optiodom_run optiodom_meta live_line
                                    floor_points sim_config)
bin="$build/bin/omniloc_fuzz"
[ -x "$bin" ] || { echo "fuzz.sh: $bin missing: cmake --preset asan && cmake --build --preset asan --target omniloc_fuzz" >&2; exit 2; }
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
for t in "${targets[@]}"; do
  "$bin" "$t" --corpus tests/fuzz/corpus/"$t" --runs "$runs" --seed "$seed" --max-seconds "$max_seconds"
done
