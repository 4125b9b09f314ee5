#!/bin/bash
# Table 2 at the paper's resolution as a SLURM job array: task k runs realizations
# [k*PER_TASK, (k+1)*PER_TASK) of every random case into one shared output folder, then
# study_gather.sbatch (submitted with a dependency) builds ensemble.h5, tables and report.
#   sbatch --array=0-9 examples/slurm/study_array.sbatch            # N = 10 x PER_TASK
#   sbatch --dependency=afterany:<array job id> examples/slurm/study_gather.sbatch
# A requeued or timed-out task is resubmitted with the same command: finished realizations are
# kept (one file each under OUTPUT/realizations/), only the one in flight is lost.
#SBATCH --job-name=periscale-table2
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=2          # MPI ranks (realizations go round robin over them)
#SBATCH --cpus-per-task=8            # OpenMP threads per rank (one impact run each)
#SBATCH --time=12:00:00
#SBATCH --output=periscale-table2-%A_%a.log
set -euo pipefail
# module load openmpi deal.ii hdf5   # on a cluster without Debian packages: see README
PERISCALE=${PERISCALE:-$HOME/periscale}     # source tree with build/ (or an installed prefix)
OUTPUT=${OUTPUT:-$SCRATCH/periscale/table2}  # must be visible to every node
PER_TASK=${PER_TASK:-3}
# ranks that share one realization (its domain decomposition); must divide the task's ranks
STUDY_RANKS_PER_REALIZATION=${STUDY_RANKS_PER_REALIZATION:-1}
a=$((SLURM_ARRAY_TASK_ID * PER_TASK))
b=$((a + PER_TASK))
export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK OMP_PLACES=cores OMP_PROC_BIND=close
srun "$PERISCALE/build/bin/uncorrelated_heterogeneity" \
  "$PERISCALE/examples/table2_uncorrelated_100ms.prm" \
  --set study/realizations=$((PER_TASK * SLURM_ARRAY_TASK_COUNT)) \
  --set study/stage=run --set study/realization_range=$a:$b \
  --set study/ranks_per_realization=$STUDY_RANKS_PER_REALIZATION --output "$OUTPUT"
