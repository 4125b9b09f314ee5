#!/bin/bash
# The mesoscale-to-impact pipeline on one node: microstructure realizations (window stage and
# impact ensembles) go round robin over the ranks; each rank solves its bound-field windows on
# its OpenMP threads. Rerunning the same command resumes (cached bound fields, finished runs).
#SBATCH --job-name=periscale-pipeline
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
#SBATCH --output=periscale-pipeline-%j.log
set -euo pipefail
PERISCALE=${PERISCALE:-$HOME/periscale}
OUTPUT=${OUTPUT:-$SCRATCH/periscale/pipeline}
export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK OMP_PLACES=cores OMP_PROC_BIND=close
srun "$PERISCALE/build/bin/pipeline" --output "$OUTPUT" "$@"
