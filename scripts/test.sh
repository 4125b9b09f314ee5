#!/usr/bin/env bash
# The test command: installs dependencies, builds, and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --test
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
# Open MPI's start-up: a program run without mpirun (most tests) is a singleton that probes UCX
# before it falls back to shared memory, 0.40 s of every start on this machine; with the ob1
# layer (shared memory between the ranks of one node) it starts in 0.20 s. (An isolated
# singleton, ess_singleton_isolated, starts in 0.05 s but every one shares the session
# directory /tmp/ompi.HOST.UID/jf.0/1: one of 40 concurrent starts failed in MPI_Init.) Set for
# the tests only (in real runs a cluster's own MCA settings win), before the build: gtest
# discovery runs the test programs.
export OMPI_MCA_pml=${OMPI_MCA_pml:-ob1}
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
# second build with AddressSanitizer + UndefinedBehaviorSanitizer (see scripts/sanitize.sh)
bash scripts/sanitize.sh
# ThreadSanitizer run of the threaded library code (clang + libomp + Archer; scripts/tsan.sh)
bash scripts/tsan.sh
