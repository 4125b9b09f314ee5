#!/usr/bin/env bash
# Sanitizer build and run (ASan + UBSan, -O1 -g, no recovery: a finding fails the run), part of
# the test command. Built into ./build-sanitize (-g1: line tables are enough for the reports and
# compile faster): randomfields and peridynamics with their unit tests, and the workflows that
# the hardening tests drive (random_fields, impact). Runs the unit tests in full and the workflow
# tests that use only those binaries. The homogenization library (deal.II, Trilinos and p4est
# in six heavy sources) and the study workflows are not built here: under ASan they cost more of
# the 30-minute CI budget than they buy. test_homogenization, test_permeability and
# test_finite_strain ran clean under this script up to 2026-12-17 (commit 06614e3); to run them
# again: cmake --build build-sanitize --target test_homogenization test_permeability
# test_finite_strain, then build-sanitize/bin/<test> (ASAN_OPTIONS=detect_leaks=0). LeakSanitizer
# is off only for programs that start MPI (OpenMPI's own allocations at exit are reported as
# leaks).
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
  -DPERISCALE_SANITIZE=address,undefined -DPERISCALE_BUILD_BENCH=OFF >/dev/null
# gtest discovery runs the test programs at build time (MPI: no leak check)
ASAN_OPTIONS=detect_leaks=0 cmake --build build-sanitize -j"$JOBS" --target test_randomfields test_peridynamics \
  test_decomposition random_fields impact
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ASAN_OPTIONS=detect_leaks=1 build-sanitize/bin/test_randomfields
# (the state-based wave-speed ratio test, 25 s under ASan, is left to the main suite: its kernel
# and driver paths run here in the other StateBased tests)
ASAN_OPTIONS=detect_leaks=1 build-sanitize/bin/test_peridynamics \
  --gtest_filter=-StateBased.ImpactWaveSpeedFollowsPWaveModulus
for isa in generic avx2; do
  ASAN_OPTIONS=detect_leaks=1 PERISCALE_KERNEL_ISA=$isa build-sanitize/bin/test_peridynamics \
    --gtest_filter='*KernelVsScalar*:TimeStep.*:Joint.*'
done
# one impact run over 2 MPI ranks (halo exchange, gathers) against one rank; MPI: no leak check
OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ASAN_OPTIONS=detect_leaks=0 OMP_NUM_THREADS=1 \
  mpirun --oversubscribe -np 2 build-sanitize/bin/test_decomposition
ASAN_OPTIONS=detect_leaks=0 ctest --test-dir build-sanitize --output-on-failure -j"$JOBS" \
  -R '^workflow\.(random_fields|json|impact\.(sigkill|rejects)|rejects_directory|fault_injection\.(truncated_ckpt|kill_writes|concurrent))'
echo "sanitizer run (address, undefined): clean"
