#!/bin/bash
# Gather step of study_array.sbatch: computes nothing; reads every finished realization file,
# writes ensemble.h5, table.csv, figures and report.md, and lists missing realizations (rerun
# their array tasks, then gather again). N must match the array's
# PER_TASK x number of tasks.
#SBATCH --job-name=periscale-table2-gather
#SBATCH --nodes=1 --ntasks=1 --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=periscale-table2-gather-%j.log
set -euo pipefail
PERISCALE=${PERISCALE:-$HOME/periscale}
OUTPUT=${OUTPUT:-$SCRATCH/periscale/table2}
N=${N:-30}
srun "$PERISCALE/build/bin/uncorrelated_heterogeneity" \
  "$PERISCALE/examples/table2_uncorrelated_100ms.prm" \
  --set study/realizations=$N --set study/stage=gather --output "$OUTPUT"
