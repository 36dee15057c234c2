#!/usr/bin/env bash
# garmentfarm workers as a Slurm job array: each array element is one long-lived pull worker that runs until
# the run is complete (exit 0) or the wall time nears: `--signal` sends SIGTERM 5 minutes before the end, and
# the worker gives its leases back so they are requeued at once. Submit with
#   sbatch --export=ALL,GARMENTFARM_SHARED=/shared/garmentfarm deploy/slurm/workers.sbatch
# (change --array for the number of workers). See deploy/README.md.
#SBATCH --job-name=garmentfarm-worker
#SBATCH --array=1-8
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=12:00:00
#SBATCH --signal=B:TERM@300
#SBATCH --output=garmentfarm-worker-%A_%a.log
set -euo pipefail

: "${GARMENTFARM_BIN:=garmentfarm}"
: "${GARMENTFARM_SHARED:?set GARMENTFARM_SHARED to the folder coordinator.sh wrote coordinator.url and token into}"
: "${GARMENTFARM_TOKEN_FILE:=$GARMENTFARM_SHARED/token}"
: "${GARMENTFARM_COORDINATOR:=$(cat "$GARMENTFARM_SHARED/coordinator.url")}"
: "${GARMENTFARM_JOBS:=${SLURM_CPUS_PER_TASK:-1}}"
: "${GARMENTFARM_SCRATCH:=${TMPDIR:-/tmp}/garmentfarm-${SLURM_JOB_ID:-0}-${SLURM_ARRAY_TASK_ID:-0}}"

# exec: the worker is the batch step's main process, so Slurm's signal reaches it.
exec "$GARMENTFARM_BIN" --log-format json worker \
  --coordinator "$GARMENTFARM_COORDINATOR" \
  --token-file "$GARMENTFARM_TOKEN_FILE" \
  --jobs "$GARMENTFARM_JOBS" \
  --worker-id "slurm-${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-0}}-${SLURM_ARRAY_TASK_ID:-0}" \
  --scratch "$GARMENTFARM_SCRATCH" \
  --on-term abandon
