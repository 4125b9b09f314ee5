#!/bin/bash
# One large impact run spread over MPI ranks (domain decomposition along x; bit-identical to one
# rank, whatever the rank and thread counts). Every rank holds arrays for the whole lattice
# (replicated layout): size the job by memory per rank (about 1.5 kB per node with microplastic
# bonds, 215 MB for the paper problem at 0.5 mm), not by the rank count. Resubmitting the same
# command resumes from OUTPUT/checkpoint.h5 (written by rank 0 every output/checkpoint_interval
# steps), on the same or another number of ranks.
#SBATCH --job-name=periscale-impact
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --cpus-per-task=4
#SBATCH --time=12:00:00
#SBATCH --output=periscale-impact-%j.log
set -euo pipefail
PERISCALE=${PERISCALE:-$HOME/periscale}
OUTPUT=${OUTPUT:-$SCRATCH/periscale/impact}
export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK OMP_PLACES=cores OMP_PROC_BIND=close
srun "$PERISCALE/build/bin/impact" --set output/checkpoint_interval=2000 --output "$OUTPUT" "$@"
