#!/usr/bin/env bash
# A Slurm job running a study (or a tuning job) over MPI: README "Running over MPI".
#   sbatch scripts/feedtune.sbatch batch scenarios/studies/baseline_matrix.json -o results/big_batch.json
# After a time-out or a cancel, submit it again with --resume added: finished jobs are kept.
#SBATCH --job-name=feedtune
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4        # ranks per node: one rank 0 in all, the others are workers
#SBATCH --cpus-per-task=2          # threads per rank: passed on as --jobs below
#SBATCH --time=02:00:00
set -euo pipefail
# srun starts the ranks (Slurm's PMIx or PMI-2 plugin: `srun --mpi=list`); feedtune reads
# SLURM_NTASKS and starts MPI. --jobs is each worker's threads and rank 0's concurrent tuning runs.
exec srun --mpi=pmix build/feedtune "$@" --jobs "${SLURM_CPUS_PER_TASK:-1}" -q
