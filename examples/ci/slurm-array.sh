#!/usr/bin/env bash
# Slurm: the verification suite as a 4-task job array, then a merge job that runs once every
# task has succeeded (afterok). Submit from the folder that holds the trusses:
#
#   mkdir -p results                  # Slurm opens the --output files before the script runs
#   jid=$(sbatch --parsable slurm-array.sh)
#   sbatch --dependency=afterok:$jid --kill-on-invalid-dep=yes \
#          --wrap 'trussclimb report merge results/shard-*.jsonl --junit results/all.xml'
#
# Every task takes its shard from Slurm's SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and
# SLURM_ARRAY_TASK_COUNT: no --shard needed. With afterok the merge runs only when every
# shard passed (a failing case exits 1, and --kill-on-invalid-dep cancels the merge); use
# --dependency=afterany:$jid to merge the results of failing shards too.
#SBATCH --job-name=trussclimb-verify
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --output=results/shard-%a.log
set -euo pipefail
exec trussclimb verify trusses/ --seeds 1..20 -j "${SLURM_CPUS_PER_TASK:-1}" \
  --jsonl "results/shard-${SLURM_ARRAY_TASK_ID}.jsonl" \
  --record-dir results/recordings
