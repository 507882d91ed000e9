#!/usr/bin/env bash
# Slurm array job: each array task scores one shard of a split with `offnet eval --shard auto`
# (the shard index is SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, the count
# SLURM_ARRAY_TASK_COUNT) and writes, in OFFNET_OUT:
#   shard_${SLURM_ARRAY_TASK_ID}.json    the shard's figures (--json), input of `offnet merge`
#   shard_${SLURM_ARRAY_TASK_ID}.jsonl   one record a scored frame (--records); when it already
#                                        exists (a requeued or resubmitted task) the task passes
#                                        --resume instead and continues where it stopped
#
# Usually submitted by scripts/cluster/submit_eval.sh, which also queues the merge job. By hand:
#   export OFFNET_BIN=/path/to/offnet OFFNET_OUT=/shared/run1 OFFNET_DATA=/shared/ORFD \
#          OFFNET_SPLIT=testing OFFNET_MODEL_ARGS="--weights /shared/offnet.safetensors" \
#          OFFNET_SIZE=1280x704
#   mkdir -p "$OFFNET_OUT/logs"
#   sbatch --array=0-7 --output="$OFFNET_OUT/logs/shard_%a.log" scripts/cluster/eval_array.sbatch
#   # when all 8 are done:
#   "$OFFNET_BIN" merge "$OFFNET_OUT"/shard_*.json --json "$OFFNET_OUT/merged.json"
#
# Environment (exported by the submitter; sbatch passes the environment on by default):
#   OFFNET_OUT         output folder, on a file system every node sees (required)
#   OFFNET_BIN         the offnet binary (default: offnet on PATH)
#   OFFNET_DATA        ORFD root (--data), unless given in the arguments
#   OFFNET_SPLIT       split (--split), unless given in the arguments
#   OFFNET_MODEL_ARGS  model flags, split on spaces: "--model geometric", "--weights W ..."
#   OFFNET_SIZE        network input size (--size WxH)
# Arguments after the script name go to `offnet eval` as they are (submit_eval.sh passes the
# user's eval flags this way, so paths with spaces survive). Do not pass --shard, --json,
# --records or --resume: this script owns them.
#
#SBATCH --job-name=offnet-eval
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "eval_array.sbatch: SLURM_ARRAY_TASK_ID is not set: submit with sbatch --array=0-(N-1)" >&2
  exit 2
fi
if [ -z "${OFFNET_OUT:-}" ]; then
  echo "eval_array.sbatch: OFFNET_OUT (output folder) is not set: export it before sbatch" >&2
  exit 2
fi
BIN="${OFFNET_BIN:-offnet}"
if ! command -v "$BIN" >/dev/null; then
  echo "eval_array.sbatch: offnet binary '$BIN' not found on $(hostname) (set OFFNET_BIN)" >&2
  exit 2
fi

args=()
[ -n "${OFFNET_DATA:-}" ] && args+=(--data "$OFFNET_DATA")
[ -n "${OFFNET_SPLIT:-}" ] && args+=(--split "$OFFNET_SPLIT")
if [ -n "${OFFNET_MODEL_ARGS:-}" ]; then
  read -r -a model_args <<<"$OFFNET_MODEL_ARGS"
  args+=("${model_args[@]}")
fi
[ -n "${OFFNET_SIZE:-}" ] && args+=(--size "$OFFNET_SIZE")
args+=("$@")

mkdir -p "$OFFNET_OUT"
json="$OFFNET_OUT/shard_${SLURM_ARRAY_TASK_ID}.json"
records="$OFFNET_OUT/shard_${SLURM_ARRAY_TASK_ID}.jsonl"
# --resume appends to the file and skips the frames it already holds; --records starts it.
if [ -e "$records" ]; then
  record_args=(--resume "$records")
else
  record_args=(--records "$records")
fi
# A requeued task must not leave an old shard JSON behind for the merge if this attempt fails.
rm -f "$json"

echo "eval_array: task ${SLURM_ARRAY_TASK_ID} (array ${SLURM_ARRAY_JOB_ID:-?}, ${SLURM_ARRAY_TASK_COUNT:-?} tasks) on $(hostname) at $(date -Is), restart ${SLURM_RESTART_COUNT:-0}"
set -x
exec "$BIN" eval "${args[@]}" --shard auto --json "$json" "${record_args[@]}"
