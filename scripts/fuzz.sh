#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, clang, ASan+UBSan) in build-fuzz/ and runs each for
# a bounded time, one after the other. Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
# (default $FEEDTUNE_FUZZ_SECONDS or 60; default all targets). Seed corpora are made here from
# the shipped files and a short log that `feedtune simulate --log` writes; the corpus each target
# grows is kept in build-fuzz/corpus/ between runs. Prints executions per target; exits non-zero
# when any target finds a crash, a sanitizer report, a leak, a time-out or an out-of-memory
# (the input is then in build-fuzz/artifacts/TARGET/).
# FEEDTUNE_FUZZ_BUILD_DIR: the build folder (default build-fuzz/); any clang folder configured
# with -DFEEDTUNE_FUZZ=ON serves, such as CI's sanitized build-sanitize/, where the targets are
# already built beside the suite.
# FEEDTUNE_BINARY: a feedtune binary for the seed log (default: build it in the build folder).
# FEEDTUNE_FUZZ_WORKERS: parallel fuzzing processes per target (default 1).
# FEEDTUNE_FUZZ_KEEP_GOING=1: go on past a finding (libFuzzer's fork mode, one child at a time),
# for long local runs while a known finding is open; every finding still fails the script.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${FEEDTUNE_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}"
SECONDS_PER_TARGET="${1:-${FEEDTUNE_FUZZ_SECONDS:-60}}"
shift $(( $# > 0 ? 1 : 0 ))
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  TARGETS=(fuzz_scenario fuzz_study fuzz_tuning_job fuzz_gantry fuzz_log_csv)
fi
WORKERS="${FEEDTUNE_FUZZ_WORKERS:-1}"

GENERATOR=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$BUILD/Makefile" ]; then GENERATOR=(-G Ninja); fi
cmake -S "$ROOT" -B "$BUILD" "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER="${FEEDTUNE_CLANG:-clang++}" -DFEEDTUNE_FUZZ=ON -DFEEDTUNE_MPI=OFF >/dev/null
BUILD_TARGETS=(--target fuzz_targets)
FEEDTUNE="${FEEDTUNE_BINARY:-}"
if [ -z "$FEEDTUNE" ]; then
  BUILD_TARGETS+=(feedtune)
  FEEDTUNE="$BUILD/feedtune"
fi
cmake --build "$BUILD" -j "${FEEDTUNE_JOBS:-2}" "${BUILD_TARGETS[@]}"

# Seeds, made afresh: every shipped JSON file for each JSON reader (a reader learns from the
# others' shapes too), the shipped CSV files and a short simulated log for the log reader.
SEEDS="$BUILD/seeds"
rm -rf "$SEEDS"
mkdir -p "$SEEDS/json" "$SEEDS/csv" "$SEEDS/gen"
find "$ROOT/scenarios" -name '*.json' -exec cp {} "$SEEDS/json/" \;
cp "$ROOT"/scenarios/*.csv "$SEEDS/csv/"
python3 - "$ROOT/scenarios/circle.json" "$SEEDS/gen/short.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["trajectory"]["duration_s"] = 0.03  # a few hundred rows: small enough to mutate quickly
s["trajectory"]["ramp_in_s"] = 0.01
json.dump(s, open(sys.argv[2], "w"), indent=1)
PY
"$FEEDTUNE" simulate "$SEEDS/gen/short.json" -q -o "$SEEDS/gen/short_results.json" \
  --log "$SEEDS/gen/short_log.csv" >/dev/null
cp "$SEEDS"/gen/*.csv "$SEEDS/csv/"
# A dictionary of every key and string value the shipped JSON files use.
python3 - "$SEEDS/json.dict" "$SEEDS"/json/*.json <<'PY'
import json, sys
words = set()
def walk(v):
    if isinstance(v, dict):
        for k, x in v.items():
            words.add(k); walk(x)
    elif isinstance(v, list):
        for x in v: walk(x)
    elif isinstance(v, str) and len(v) < 40:
        words.add(v)
for f in sys.argv[2:]:
    walk(json.load(open(f)))
with open(sys.argv[1], "w") as out:
    for w in sorted(words):
        out.write("%s\n" % json.dumps(json.dumps(w)))
    for t in ["{", "}", "[", "]", ":", ",", "null", "true", "false", "-1e400", "1e308", "0.0"]:
        out.write("%s\n" % json.dumps(t))
PY

cd "$BUILD"  # -jobs writes its fuzz-N.log files into the working folder
status=0
summary=()
for t in "${TARGETS[@]}"; do
  corpus="$BUILD/corpus/$t"
  artifacts="$BUILD/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  touch "$BUILD/.fuzz-start-$t"  # inputs found by this run are newer than it
  seeds="$SEEDS/json"
  dict=(-dict="$SEEDS/json.dict")
  if [ "$t" = fuzz_log_csv ]; then seeds="$SEEDS/csv"; dict=(); fi
  log="$BUILD/$t.log"
  echo "== $t: ${SECONDS_PER_TARGET} s"
  parallel=()
  if [ "$WORKERS" -gt 1 ]; then parallel=(-jobs="$WORKERS" -workers="$WORKERS"); fi
  if [ "${FEEDTUNE_FUZZ_KEEP_GOING:-0}" = 1 ]; then
    parallel=(-fork="$WORKERS" -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  fi
  rc=0
  # -timeout: one input taking seconds is a hang to report; -rss_limit_mb: a reader must not
  # allocate gigabytes for a few kilobytes of input.
  # The inputs go through files (the readers' own entry): on tmpfs when there is one.
  TMPDIR="${FEEDTUNE_FUZZ_TMPDIR:-$([ -w /dev/shm ] && echo /dev/shm || echo "${TMPDIR:-/tmp}")}" \
  ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}" \
    "$BUILD/tests/fuzz/$t" "$corpus" "$seeds" "${dict[@]}" "${parallel[@]}" \
    -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    -print_final_stats=1 -artifact_prefix="$artifacts/" </dev/null >"$log" 2>&1 || rc=$?
  if [ "$WORKERS" -gt 1 ]; then cat fuzz-*.log >>"$log" 2>/dev/null || true; rm -f fuzz-*.log; fi
  execs=$(awk '/stat::number_of_executed_units/ {s += $2} END {print s + 0}' "$log")
  if [ "${FEEDTUNE_FUZZ_KEEP_GOING:-0}" = 1 ]; then  # fork mode: the last "#N: cov: ..." line
    execs=$(awk '/^#[0-9]+: cov/ {n = substr($1, 2) + 0} END {print n + 0}' "$log")
  fi
  found=$(find "$artifacts" -type f -newer "$BUILD/.fuzz-start-$t" | wc -l)
  rm -f "$BUILD/.fuzz-start-$t"
  if [ "$rc" -ne 0 ] || [ "$found" -ne 0 ]; then
    status=1
    echo "$t: FAILED (exit $rc, $found input(s) in $artifacts); log: $log"
    grep -E 'ERROR|SUMMARY|finding|runtime error' "$log" | head -20 || true
  fi
  summary+=("$(printf '%-18s %12s executions  %s crash input(s)' "$t" "$execs" "$found")")
done
echo "== fuzzing summary (${SECONDS_PER_TARGET} s per target)"
printf '%s\n' "${summary[@]}"
exit "$status"
