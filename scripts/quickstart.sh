#!/usr/bin/env bash
# The README's first command: installs the dependencies, builds, and runs the main tuning job
# (paper 000's proposed controller around Table 3 on realistic hardware, worst-case contour
# error vs energy over nine scenarios, scenarios/tune/realistic_set.json; about two minutes on
# 2 cores), printing the front and writing results/realistic_set_tune.json and
# results/realistic_set_tune_points.json. --resume: a rerun after Ctrl-C continues from the
# checkpoint (and starts afresh when there is none).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/install-deps.sh"
bash "$ROOT/scripts/build.sh"
cd "$ROOT"
"${FEEDTUNE_BUILD_DIR:-$ROOT/build}/feedtune" tune scenarios/tune/realistic_set.json -o results/realistic_set_tune.json --jobs 2 --resume
