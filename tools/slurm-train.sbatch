#!/usr/bin/env bash
# One training run as one Slurm job: one rank per task, each update's gradient blocks spread over
# the ranks (the weights of one process), each rank with --cpus-per-task worker threads. Rank 0
# writes the run directory.
#
#   sbatch --ntasks=2 --cpus-per-task=4 tools/slurm-train.sbatch --out runs/big --block-size 64
#   (any `formation train` flag or key may follow; at most one useful rank per gradient block:
#   batch-size / block-size blocks, 2 by default)
#
# Resubmitting with `--resume DIR` continues a stopped run, with any task count. At its time
# limit Slurm sends SIGTERM: every rank stops after the same iteration, rank 0 writes the
# checkpoint, and the job's exit code is 128 + 15.
#SBATCH --job-name=formation-train
#SBATCH --ntasks=2
#SBATCH --cpus-per-task=1
set -euo pipefail
formation=${FORMATION:-$(dirname "$0")/../build/release/trainer/formation}
threads=${SLURM_CPUS_PER_TASK:-1}
export OMP_NUM_THREADS=$threads  # task/none binds nothing: each rank would see every core
# Debian's Open MPI uses external PMIx: srun needs --mpi=pmix (cluster-notes.md §5).
exec srun --mpi=pmix --kill-on-bad-exit=1 "$formation" train --threads "$threads" "$@"
