#!/bin/bash
# Every figure of a small run of each workflow is made (plots on) and passes the figure rules of
# scripts/periscale/figures.py (save_figure refuses a figure that breaks one: units on every
# axis and colour bar, fonts >= 8 pt, perceptual colour maps, one colour range per quantity, log
# scales for heavy-tailed property fields, legends for categories, integer ticks for counts, no
# overlapping text); a missing figure or a broken rule fails. Also: batch-log progress lines with an ETA (no TTY).
# Skipped (77) without matplotlib/h5py in the figure interpreter.
# Usage: check_figures.sh BIN_DIR WORK_DIR PROBLEM_DIR (tests/workflows/problems)
set -u
bin=$1 work=$2 problems=$3
py=${PERISCALE_PYTHON:-/usr/bin/python3}
"$py" -c "import matplotlib, h5py" 2> /dev/null || { echo "matplotlib/h5py missing: skipped"; exit 77; }
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
export OMP_NUM_THREADS=2
run() {
  local log=$1
  shift
  "$@" > /dev/null 2> "$log" || { echo "FAIL: $* (rc $?)"; cat "$log"; exit 1; }
  if grep -q "warning.*\(plot\|figure\)" "$log"; then echo "FAIL: figures of $*:"; cat "$log"; exit 1; fi
}
run rf2.log "$bin/random_fields" --set lattice/dim=2 --set lattice/nx=24 --set lattice/ny=16 \
  --set ensemble/n_realizations=2 --set correlation/correlation_length=0.004 --output rf2
run impact.log "$bin/impact" --set discretization/spacing=2e-3 --set solver/end_time=4e-6 \
  --set geometry/column_size=0.02,0.01,0.01 --set geometry/impactor_size=0.004,0.01,0.01 \
  --set output/times=1e-6,4e-6 --output impact
run bounds.log "$bin/bounds_convergence" --set study/deltas=1,2 --set study/realizations=2 \
  --output bounds
run perm.log "$bin/permeability_bounds" --set study/deltas=1,2 --set study/realizations=3 \
  --output perm
run fs.log "$bin/finite_strain_bounds" --set study/deltas=1,2 --set study/realizations=2 \
  --output fs
run study.log "$bin/uncorrelated_heterogeneity" --set discretization/spacing=2e-3 \
  --set study/speeds=100 --set study/end_times=16e-6 --set study/realizations=2 \
  --set study/cases=homogeneous,weibull_K_m0.5 --output study
run pipeline.log "$bin/pipeline" --set discretization/spacing=2e-3 --set geometry/column_size=0.02,0.01,0.01 \
  --set geometry/impactor_size=0.004,0.01,0.01 --set microstructure/voxels_per_grain=1 \
  --set window/sizes=2e-3 --set study/realizations=2 --set study/end_times=4e-6 --output pipeline
# a study on a problem file (tests/workflows/problems/study_plate.prm, output/plots back on)
run problem_study.log "$bin/uncorrelated_heterogeneity" "$problems/study_plate.prm" \
  --set output/plots=true --set study/cases=homogeneous,weibull_s0_m0.5 --output problem_study
for f in rf2/fig3_realizations.png rf2/covariance.png impact/midplane.png impact/arrival_times.png \
  bounds/hierarchy.png perm/hierarchy.png fs/hierarchy.png study/wave_speed_convergence.png study/midplane_speed_v100.png \
  study/tracer_velocity_v100.png study/property_fields.png pipeline/pipeline_fields.png \
  problem_study/load_time_v300.png problem_study/peak_reactions.png; do
  [ -s "$f" ] || { echo "FAIL: figure $f not made"; exit 1; }
done
n=$(find . -name '*.png' | wc -l)
# progress in a batch log: each finished realization prints its ETA
grep -q "on this rank, ETA" study.log || { echo "FAIL: no progress/ETA line in the study log"; cat study.log; exit 1; }
echo "figures: $n PNG files made, every axis and colour bar labelled, every figure rule kept; progress lines with ETA"
