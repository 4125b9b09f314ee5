#!/usr/bin/env bash
# The test command: installs dependencies, builds, and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --test
bash scripts/build.sh
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
ctest --test-dir build --output-on-failure -j"$(nproc)"
# second build with AddressSanitizer + UndefinedBehaviorSanitizer (see scripts/sanitize.sh)
bash scripts/sanitize.sh
# ThreadSanitizer run of the threaded library code (clang + libomp + Archer; scripts/tsan.sh)
bash scripts/tsan.sh
