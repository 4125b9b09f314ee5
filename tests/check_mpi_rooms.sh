#!/usr/bin/env bash
# The peridynamics library's MPI calls live in the domain (domain.h/.cc) and the checkpoint
# writer (system_checkpoint.cc) only: physics code asks the Domain for collective operations.
# Fails listing every MPI call found elsewhere under peridynamics/.
#   bash tests/check_mpi_rooms.sh [source_dir]
set -euo pipefail
src=${1:-$(dirname "$0")/..}
hits=$(grep -rnE '\bMPI_[A-Z][a-z_]+[[:space:]]*\(' "$src/peridynamics" \
  --include='*.cc' --include='*.h' --include='*.inc' |
  grep -vE '/(src/domain\.cc|include/periscale/peridynamics/domain\.h|src/system_checkpoint\.cc):' || true)
if [ -n "$hits" ]; then
  echo "MPI calls outside the domain and checkpoint sources:"
  echo "$hits"
  exit 1
fi
echo "no MPI call outside peridynamics/src/domain.cc, domain.h and system_checkpoint.cc"
