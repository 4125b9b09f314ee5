#!/usr/bin/env bash
# bounds_convergence with HDF5 windows and hostile sizes (hardening issue, items 1, 7, 11, 12,
# 14): a 3D 4x4x4 array under the default dim = 2 is solved as 3D (was a heap overflow: buffers
# sized from the parameter, the window from the file); an explicit conflicting dim, NaN, 0.6 and
# out-of-range phase ids are rejected naming the file; windows too large for memory, too many
# grains, empty and duplicate lists are refused before any work.
# Usage: check_bounds_hdf5.sh BIN_DIR WORK_DIR
set -uo pipefail
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
/usr/bin/python3 - "$work" <<'PY' || fail "cannot write the test arrays (python3-h5py)"
import sys, h5py, numpy as np
d = sys.argv[1]; rng = np.random.default_rng(1)
with h5py.File(f"{d}/w444.h5", "w") as f: f["phase"] = rng.integers(0, 2, (4, 4, 4)).astype(float)
for name, bad in (("nan", np.nan), ("frac", 0.6), ("three", 2.0), ("huge", 1e20)):
    a = rng.integers(0, 2, (8, 8)).astype(float); a[3, 3] = bad
    with h5py.File(f"{d}/w_{name}.h5", "w") as f: f["phase"] = a
PY
B=$bin/bounds_convergence
expect_error() { # name, regex, args...
  local name=$1 re=$2; shift 2
  "$B" "$@" --output "$work/$name" >"$work/$name.log" 2>&1 && fail "$name: accepted"
  local rc=$?
  [[ $rc -eq 1 ]] || fail "$name: exit code $rc: $(tail -3 "$work/$name.log")"
  grep -Eq "$re" "$work/$name.log" || fail "$name: message: $(tail -2 "$work/$name.log")"
  [[ -z $(ls "$work/$name" 2>/dev/null | grep -v parameters.prm) ]] || fail "$name: wrote $(ls "$work/$name")"
}
"$B" --set microstructure/type=hdf5 --set microstructure/hdf5_file="$work/w444.h5" \
  --set study/physics=scalar --set output/plots=false --output "$work/ok3d" >"$work/ok3d.log" 2>&1 ||
  fail "3D file under the default dim: $(tail -3 "$work/ok3d.log")"
grep -q '"dim": 3,' "$work/ok3d/summary.json" || fail "3D window not reported as 3D"
expect_error dim2 "microstructure/dim.*rank of" --set microstructure/type=hdf5 \
  --set microstructure/dim=2 --set microstructure/hdf5_file="$work/w444.h5"
# an id beyond the phases: the phase table is what is missing (issue 16), not the file
expect_error id_three "microstructure/phase_table.*every id 0..2 of .*w_three.h5" --set microstructure/type=hdf5 \
  --set microstructure/hdf5_file="$work/w_three.h5"
for n in nan frac huge; do
  expect_error id_$n "w_$n.h5.*microstructure/hdf5_file.*integer phase ids 0..1" --set microstructure/type=hdf5 \
    --set microstructure/hdf5_file="$work/w_$n.h5"
done
expect_error memory "study/deltas.*GB per rank" --set study/deltas=100000
expect_error ppg "pixels_per_grain.*GB per rank" --set microstructure/pixels_per_grain=100000
expect_error grains "grains_per_window.*at least one pixel" --set microstructure/type=polycrystal \
  --set microstructure/grains_per_window=1e9
expect_error empty_physics "study/physics.*at least one" --set study/physics=
expect_error empty_bcs "study/boundary_conditions.*at least one" --set study/boundary_conditions=
expect_error dup_deltas "given twice.*study/deltas" --set study/deltas=2,2
expect_error overflow "phase0_bulk_modulus.*contrast" --set microstructure/phase0_bulk_modulus=1e308
echo "bounds_convergence HDF5 and size checks: all as expected"
