#!/usr/bin/env bash
# Installs feedtune's build and test dependencies from Debian's packages.
# Idempotent: packages already present are left alone; safe to run repeatedly.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev          # small fixed-size linear algebra in the hot loop
  libceres-dev           # system identification: least squares, autodiff Jets, covariance
  libsuitesparse-dev libgoogle-glog-dev  # under Ceres: CHOLMOD and glog, whose messages identification routes
  libnlopt-cxx-dev       # gain tuning (tuner/search.cpp uses its C API, libnlopt-dev)
  libnlopt-dev
  libpagmo-dev           # multi-objective populations: NSGA-II, MOEA/D, NSPSO (tuner/population_search.cpp)
  nlohmann-json3-dev     # scenario and results JSON (I/O layer only)
  libcli11-dev           # command-line parsing: header-only, subcommands, typed options
  libfmt-dev             # formatting of tables and messages
  libcereal-dev          # binary messages between MPI ranks (header-only)
  libgtest-dev libgmock-dev  # unit and system tests
  libbenchmark-dev       # closed-loop cost benchmark
  libxsimd-dev           # the benchmark's flat SIMD yardstick: batches and vector pow/tanh (header-only)
  python3 python3-matplotlib python3-numpy  # reports and plots
  chromium fonts-dejavu-core  # the report test renders the HTML page headless
  clang libclang-rt-14-dev  # libFuzzer and the sanitizer runtimes (scripts/fuzz.sh, scripts/tsan.sh)
  libomp-dev             # LLVM's OpenMP runtime and its ThreadSanitizer tool, Archer (scripts/tsan.sh)
)

# --mpi: Open MPI as well, for `mpirun -n N feedtune batch|tune` and its tests (README "Running
# over MPI"); the default build and tests do not need it.
if [ "${1:-}" = "--mpi" ]; then
  PACKAGES+=(libopenmpi-dev openmpi-bin)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
