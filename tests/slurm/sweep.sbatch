#!/bin/bash
# One task of an `origami sweep` array job: shard $SLURM_ARRAY_TASK_ID of
# $SLURM_ARRAY_TASK_COUNT, with as many runs at a time as the task has CPUs.
#
#   sbatch --array=0-9 --cpus-per-task=4 sweep.sbatch MANIFEST OUT_DIR
#   # when every task has ended:
#   origami sweep --merge OUT_DIR
#
# --resume makes a resubmitted (preempted, failed) task do only what its shard lacks.
# ORIGAMI names the binary when it is not on the PATH. OUT_DIR must be on a file system
# every node sees.
#SBATCH --job-name=origami-sweep
#SBATCH --cpus-per-task=1
set -euo pipefail
manifest=${1:?usage: sbatch --array=0-N sweep.sbatch MANIFEST OUT_DIR}
out=${2:?usage: sbatch --array=0-N sweep.sbatch MANIFEST OUT_DIR}
exec "${ORIGAMI:-origami}" sweep "$manifest" --out "$out" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume
