#!/usr/bin/env bash
# Closed-loop cost benchmark: builds tests/bench/closed_loop_bench (Release,
# -DFEEDTUNE_BENCHMARKS=ON) in build-bench/ and runs it with repetitions in random interleaved
# order (so a drifting machine load hits every benchmark alike). Prints each repetition, the
# medians of the cost per channel-step (axis-step on the feed drive, carriage-step on the
# gantry) of the flat, hand-written loops (feed drive: PD, SO-RTSM, ARTSM, C1 and the two SMC
# loops with std::pow stubbed out; gantry: C1 and PD, and three C1 variants that add back
# pieces of simulate()'s work), of simulate() for every registered controller type on both
# machines (with the exact contour error for the types with a flat loop), the framework /
# flat ratio per type and machine against the issue's 1.3x target (naming the yardstick of
# the types without a flat loop of their own), where the gantry's framework cost goes, the
# flat SIMD yardstick (flat_simd/pd, flat_simd/artsm: the flat loops for 64 lanes in AVX2
# batches) with flat / flat_simd and framework / flat_simd against the lockstep target 1.5, the
# share of the flat SMC loops spent in fractional powers, the same-maths checks and the
# allocation check. The JSON results (with a context block) go to
# build-bench/closed_loop_bench.json.
#
# Usage: scripts/bench.sh [benchmark options], for example --duration_s=1 (simulated time per
# run: default the whole 10 s butterfly on the feed drive; the gantry's 1.25 s circle is cut
# to it when shorter) or --benchmark_filter=gantry.
# Environment: FEEDTUNE_BENCH_REPETITIONS (default 5), FEEDTUNE_BUILD_JOBS (default 2),
# FEEDTUNE_BENCH_BUILD_DIR (default build-bench), FEEDTUNE_BENCH_MAX_LOAD (default 0.5) and
# FEEDTUNE_BENCH_LOAD_WAIT_S (default 1200): after building, wait until the 1-minute load
# average is at most the former, checking every 15 s for at most the latter, then run anyway
# with a warning.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${FEEDTUNE_BENCH_BUILD_DIR:-$ROOT/build-bench}"
REPETITIONS="${FEEDTUNE_BENCH_REPETITIONS:-5}"
JOBS="${FEEDTUNE_BUILD_JOBS:-2}"
MAX_LOAD="${FEEDTUNE_BENCH_MAX_LOAD:-0.5}"
LOAD_WAIT_S="${FEEDTUNE_BENCH_LOAD_WAIT_S:-1200}"

cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFEEDTUNE_BENCHMARKS=ON
cmake --build "$BUILD" -j "$JOBS" --target closed_loop_bench

waited=0
while :; do
  load="$(cut -d' ' -f1 /proc/loadavg)"
  if awk -v l="$load" -v m="$MAX_LOAD" 'BEGIN { exit !(l <= m) }'; then
    echo "load average $load <= $MAX_LOAD: measuring"
    break
  fi
  if [ "$waited" -ge "$LOAD_WAIT_S" ]; then
    echo "WARNING: load average still $load > $MAX_LOAD after ${waited} s; measuring anyway, the numbers are suspect"
    break
  fi
  echo "load average $load > $MAX_LOAD: waiting (${waited} s so far)"
  sleep 15
  waited=$((waited + 15))
done
trap 'echo "load average after the run: $(cut -d" " -f1-3 /proc/loadavg)"' EXIT

"$BUILD/tests/bench/closed_loop_bench" \
  --benchmark_repetitions="$REPETITIONS" \
  --benchmark_enable_random_interleaving=true \
  --benchmark_out="$BUILD/closed_loop_bench.json" \
  --benchmark_out_format=json \
  "$@"
