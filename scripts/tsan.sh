#!/usr/bin/env bash
# ThreadSanitizer run of the threaded library code (part of the test command, after the
# ASan/UBSan run). OpenMP under TSan needs an OpenMP runtime that tells TSan about its own
# synchronization: GCC's libgomp does not (every parallel region would be reported), so this
# build uses clang with LLVM's libomp and its Archer tool (OMP_TOOL_LIBRARIES), both in
# Debian 12's clang-14 / libomp-14-dev. Built into ./build-tsan: randomfields, peridynamics and
# their unit tests, run on 3 threads. Not covered: homogenization, whose deal.II and
# Trilinos libraries link libgomp themselves (two OpenMP runtimes in one process); its threaded
# paths are covered by the ASan run and the bit-identity / stress tests instead.
# A finding fails the run (halt_on_error).
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}
LLVM=${LLVM:-/usr/lib/llvm-14}
if ! command -v clang++-14 >/dev/null || [ ! -e "$LLVM/lib/libarcher.so" ]; then
  echo "tsan: clang++-14 or $LLVM/lib/libarcher.so (libomp-14-dev) missing: skipped" >&2
  exit 0
fi
CC=clang-14 CXX=clang++-14 cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g -Wno-pass-failed" -DPERISCALE_SANITIZE=thread -DPERISCALE_BUILD_BENCH=OFF >/dev/null
export OMP_TOOL_LIBRARIES=$LLVM/lib/libarcher.so ARCHER_OPTIONS=verbose=0
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 ignore_noninstrumented_modules=1"
cmake --build build-tsan -j"$JOBS" --target test_randomfields test_peridynamics
# one pass at 3 threads on however many cores (oversubscribed threads interleave more); the
# 128^3 embedding cases are skipped (not threaded differently, 10x slower under TSan)
export OMP_NUM_THREADS=3
build-tsan/bin/test_randomfields --gtest_filter='-*Hard3D*'
build-tsan/bin/test_peridynamics \
  --gtest_filter='Peridynamics.SameResults*:Peridynamics.Momentum*:Peridynamics.Checkpoint*:Peridynamics.ContactList*:Peridynamics.Fragments*:*KernelVsScalar*:TimeStep.*:Joint.*'
echo "thread sanitizer run (randomfields, peridynamics; clang + libomp + Archer): clean"
