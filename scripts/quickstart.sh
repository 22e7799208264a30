#!/usr/bin/env bash
# The README's first command: installs the dependencies, builds, and runs the default
# scenario (paper 000 feed drive on the butterfly), printing a summary table and writing
# results/default.json.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/install-deps.sh"
bash "$ROOT/scripts/build.sh"
cd "$ROOT"
"${FEEDTUNE_BUILD_DIR:-$ROOT/build}/feedtune" simulate scenarios/default.json -o results/default.json
