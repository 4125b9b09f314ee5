#!/usr/bin/env bash
# Installs every system dependency of periscale from Debian 12 packages.
# Idempotent: packages already present are skipped by apt. Needs root (or sudo).
#   install-deps.sh          what the build and the workflows need
#   install-deps.sh --test   also ParaView (pvpython), for the test that opens every XDMF,
#                            clang-14 + libomp-14-dev for the ThreadSanitizer run (scripts/tsan.sh)
#                            and LAMMPS (lmp), the independent code the PERI tests compare with
#   install-deps.sh --bench  also LAMMPS (lmp, with the PERI package), for the side-by-side
#                            benchmarks in bench/lammps/ (options combine: --test --bench)
set -euo pipefail
PACKAGES=(
  build-essential cmake pkg-config git
  libdeal.ii-dev            # deal.II 9.4 (MPI, p4est, PETSc, Trilinos, UMFPACK)
  libhdf5-mpi-dev           # the OpenMPI HDF5 that Debian's deal.II links: one HDF5 everywhere
  libeigen3-dev libsuitesparse-dev libgsl-dev libfftw3-dev
  libgtest-dev libbenchmark-dev
  libopenmpi-dev openmpi-bin
  python3-matplotlib python3-h5py python3-numpy
)
for option in "$@"; do
  case "$option" in
    --test)
      PACKAGES+=(paraview python3-paraview) # ParaView 5.11: XDMF3 and legacy XDMF readers
      PACKAGES+=(xvfb xauth)                # a display for ParaView's renders in the tests
      PACKAGES+=(clang-14 libomp-14-dev)    # TSan with LLVM OpenMP + Archer
      PACKAGES+=(lammps) ;;                 # peri/lps, peri/pmb: StateBased.*Lammps* tests
    --bench) PACKAGES+=(lammps) ;;          # LAMMPS 2022 (peri/pmb, peri/lps)
    *) echo "install-deps.sh: unknown option '$option' (allowed: --test, --bench)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "[install-deps] all ${#PACKAGES[@]} packages already installed"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "[install-deps] installing: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "[install-deps] done"
