#!/usr/bin/env bash
# Closed-loop cost benchmark: builds tests/bench/closed_loop_bench (Release,
# -DFEEDTUNE_BENCHMARKS=ON) in build-bench/ and runs it with repetitions in random interleaved
# order (so a drifting machine load hits every benchmark alike). Prints each repetition, the
# medians, the cost per axis-step of the flat loop, the framework and the framework with the
# exact contour error, the framework / flat ratio against the 1.3x target, and the allocation
# check. The JSON results (with a context block) go to build-bench/closed_loop_bench.json.
#
# Usage: scripts/bench.sh [benchmark options], for example --duration_s=1 (simulated time per
# run, default the whole 10 s butterfly) or --benchmark_filter=framework.
# Environment: FEEDTUNE_BENCH_REPETITIONS (default 5), FEEDTUNE_BUILD_JOBS (default 2),
# FEEDTUNE_BENCH_BUILD_DIR (default build-bench).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${FEEDTUNE_BENCH_BUILD_DIR:-$ROOT/build-bench}"
REPETITIONS="${FEEDTUNE_BENCH_REPETITIONS:-5}"
JOBS="${FEEDTUNE_BUILD_JOBS:-2}"

cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFEEDTUNE_BENCHMARKS=ON
cmake --build "$BUILD" -j "$JOBS" --target closed_loop_bench

"$BUILD/tests/bench/closed_loop_bench" \
  --benchmark_repetitions="$REPETITIONS" \
  --benchmark_enable_random_interleaving=true \
  --benchmark_out="$BUILD/closed_loop_bench.json" \
  --benchmark_out_format=json \
  "$@"
