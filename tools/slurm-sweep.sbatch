#!/usr/bin/env bash
# A seed sweep as one Slurm job: one rank per task, the seeds spread over the ranks (entry m of
# --seeds on rank m mod ntasks), each rank with --cpus-per-task worker threads.
#
#   sbatch --ntasks=8 --cpus-per-task=2 tools/slurm-sweep.sbatch --seeds 1-32 --out runs/sweep
#   (any `formation sweep` flag or training key may follow; --out must be on a file system that
#   every node sees)
#
# Submitting the same command again continues the sweep: finished seeds are kept, stopped ones
# resume from their checkpoints with the bits of an uninterrupted run. At its time limit Slurm
# sends SIGTERM: every rank stops at its next iteration with a checkpoint (the default KillWait of
# 30 s is plenty), and the job's exit code is 128 + 15.
#SBATCH --job-name=formation-sweep
#SBATCH --ntasks=2
#SBATCH --cpus-per-task=1
set -euo pipefail
formation=${FORMATION:-$(dirname "$0")/../build/release/trainer/formation}
threads=${SLURM_CPUS_PER_TASK:-1}
export OMP_NUM_THREADS=$threads  # task/none binds nothing: each rank would see every core
# Debian's Open MPI uses external PMIx: srun needs --mpi=pmix (cluster-notes.md §5).
exec srun --mpi=pmix --kill-on-bad-exit=1 "$formation" sweep --threads "$threads" "$@"
