#!/usr/bin/env bash
# The README's second command: installs the dependencies (no-op when present), builds with
# warnings as errors, and runs the whole test suite with CTest. Exits non-zero on failure.
# FEEDTUNE_CTEST_ARGS: extra CTest arguments (.ci/run's sanitizer stage excludes some tests).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/install-deps.sh"
bash "$ROOT/scripts/build.sh" -DFEEDTUNE_WERROR=ON "$@"
cd "${FEEDTUNE_BUILD_DIR:-$ROOT/build}"
# shellcheck disable=SC2086  # the extra arguments are words
ctest --output-on-failure -j "${FEEDTUNE_JOBS:-2}" ${FEEDTUNE_CTEST_ARGS:-}
