#!/usr/bin/env bash
# Configures and builds feedtune incrementally in build/ (or $FEEDTUNE_BUILD_DIR).
# Extra arguments go to the CMake configure step, e.g. -DFEEDTUNE_WERROR=ON.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${FEEDTUNE_BUILD_DIR:-$ROOT/build}"
GENERATOR=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$BUILD/Makefile" ]; then GENERATOR=(-G Ninja); fi
cmake -S "$ROOT" -B "$BUILD" "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE="${FEEDTUNE_BUILD_TYPE:-Release}" "$@" >/dev/null
cmake --build "$BUILD" -j "${FEEDTUNE_JOBS:-2}"
