#!/usr/bin/env bash
# Builds feedtune and its tests with ThreadSanitizer (clang, libomp) in build-tsan/ and runs the
# tests that run threads: the OpenMP batch engine (batch --jobs 2, the engine's thread-count
# tests) and the tuner's parallel runs (threads 2, tune --jobs 2, resume after a kill). Exits
# non-zero when a test fails or ThreadSanitizer reports anything, in the test program or in a
# feedtune it starts (reports: build-tsan/tsan/). Extra arguments go to the test program, e.g.
# --gtest_filter=... to run other tests.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${FEEDTUNE_TSAN_BUILD_DIR:-$ROOT/build-tsan}"
CLANG="${FEEDTUNE_CLANG:-clang++}"

# The threaded tests; the heavy claims tests (Paper000*, RealisticHardware*) run their threads
# through the same code and would only add minutes under ThreadSanitizer's slowdown.
FILTER='BatchTest.ResultsDoNotDependOnThreadCount:BatchTest.ResumeAfterSigkillEqualsUninterruptedRun'
FILTER+=':CliTest.EveryShippedStudyRuns'
FILTER+=':TunerJobTest.ThreadCountDoesNotChangeTheResult:TunerResumeTest.*'
FILTER+=':Tuner.*:TunerPopulation.*'  # the population algorithms' parallel batches (pagmo)
# The binary's SIGKILL and resume for each population algorithm repeats, three times over,
# what TunerResumeTest.SigkillThenResumeEqualsUninterruptedRun and TunerPopulation.* check here.
FILTER+='-TunerResumeTest.SigkillThenResumeEqualsUninterruptedRunForEachPopulationAlgorithm'
# The test files that hold them: only these are built (FEEDTUNE_TEST_FILES). Set
# FEEDTUNE_TSAN_TEST_FILES= (empty) to build every test file, to run other tests.
TEST_FILES="${FEEDTUNE_TSAN_TEST_FILES-batch_test.cpp;cli_test.cpp;tuner_job_test.cpp;tuner_test.cpp}"

GENERATOR=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$BUILD/Makefile" ]; then GENERATOR=(-G Ninja); fi
cmake -S "$ROOT" -B "$BUILD" "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER="$CLANG" -DFEEDTUNE_TSAN=ON -DFEEDTUNE_MPI=OFF \
  "-DFEEDTUNE_TEST_FILES=$TEST_FILES" >/dev/null  # Open MPI is not instrumented
cmake --build "$BUILD" -j "${FEEDTUNE_JOBS:-2}" --target feedtune feedtune_tests

# Each pattern of the filter must select a test of the program built: a test moved to a file
# not built here would otherwise drop out of this stage unnoticed.
if [ $# -eq 0 ]; then
  IFS=: read -r -a patterns <<<"${FILTER%%-*}"
  for pattern in "${patterns[@]}"; do
    if ! "$BUILD/tests/feedtune_tests" --gtest_list_tests --gtest_filter="$pattern" | grep -q '^  '; then
      echo "tsan: no test matches '$pattern' in the files built ($TEST_FILES)" >&2
      exit 1
    fi
  done
fi

# libomp's own synchronisation is not instrumented; Archer, LLVM's OpenMP tool for TSan, tells
# TSan about it (barriers, critical sections, the end of a parallel region), and
# ignore_noninstrumented_modules (as Archer asks) drops the pthread calls libomp and Archer make
# themselves, whose order TSan cannot see; the project's own accesses stay checked.
ARCHER="$(dirname "$(readlink -f "$(command -v "$CLANG")")")/../lib/libarcher.so"
if [ ! -f "$ARCHER" ]; then
  echo "tsan: $ARCHER not found (Debian: libomp-dev)" >&2
  exit 1
fi
REPORTS="$BUILD/tsan"
rm -rf "$REPORTS"
mkdir -p "$REPORTS"
rc=0
(
  cd "$BUILD"
  OMP_TOOL_LIBRARIES="$ARCHER" \
  TSAN_OPTIONS="suppressions=$ROOT/tests/tsan.supp ignore_noninstrumented_modules=1 log_path=$REPORTS/report history_size=4 ${TSAN_OPTIONS:-}" \
    tests/feedtune_tests --gtest_filter="$FILTER" "$@"
) || rc=$?
if compgen -G "$REPORTS/report*" >/dev/null; then
  echo "tsan: ThreadSanitizer reports:"
  cat "$REPORTS"/report*
  rc=1
fi
if [ "$rc" -ne 0 ]; then echo "tsan: FAILED"; else echo "tsan: no data race reported"; fi
exit "$rc"
