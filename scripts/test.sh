#!/usr/bin/env bash
# The test command: installs dependencies, builds, and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --test
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
# Open MPI's start-up: a program run without mpirun (most tests) is a singleton that forks an
# orted and probes UCX, 0.35 s of every start on this machine; an isolated singleton with the ob1
# layer (shared memory between the ranks of one node) starts in 0.05 s. mpirun runs use ob1 too.
# Set for the tests only (in real runs a cluster's own MCA settings win), before the build:
# gtest discovery runs the test programs.
export OMPI_MCA_pml=${OMPI_MCA_pml:-ob1} OMPI_MCA_ess_singleton_isolated=${OMPI_MCA_ess_singleton_isolated:-1}
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
# second build with AddressSanitizer + UndefinedBehaviorSanitizer (see scripts/sanitize.sh)
bash scripts/sanitize.sh
# ThreadSanitizer run of the threaded library code (clang + libomp + Archer; scripts/tsan.sh)
bash scripts/tsan.sh
