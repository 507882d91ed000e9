#!/usr/bin/env bash
# Scores a split on a Slurm cluster in N shards: submits eval_array.sbatch as an array of N tasks
# (task i runs `offnet eval --shard auto`, i.e. shard i of N, writing DIR/shard_i.json and
# DIR/shard_i.jsonl) and a merge job that starts once every task succeeded
# (--dependency=afterok) and runs `offnet merge` over the N shard JSONs, writing
# DIR/merged.json and the printed table to DIR/merged.txt. Prints the two job ids.
#
# usage: scripts/cluster/submit_eval.sh --shards N --out DIR [--partition P] [--time T]
#            [--bin OFFNET] [--wait [--timeout S]] -- <offnet eval flags>
#   e.g. submit_eval.sh --shards 8 --out /shared/run1 -- \
#          --data /shared/ORFD --split testing --weights /shared/offnet.safetensors
#   --shards N    number of array tasks (shards), 1 or more
#   --out DIR     output folder, on a file system every node sees (made if missing). Submitting
#                 again into the same DIR resumes each shard from its .jsonl records.
#   --partition P / --time T   passed to sbatch for both jobs
#   --bin OFFNET  the offnet binary (default $OFFNET_BIN, else offnet on PATH, else this
#                 checkout's build/offnet); must be reachable at the same path on the nodes
#   --wait        block until the merge job ends; exit 0 only when every shard and the merge
#                 succeeded (polls scontrol, so it needs no accounting database)
#   --timeout S   with --wait: give up (cancel both jobs, exit 1) after S seconds (default: none)
# The eval flags must not contain --shard, --shard-count, --json, --records or --resume: the
# array script sets them. Relative paths in them are resolved from the current folder, which is
# the jobs' working folder too.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)"
usage() {
  sed -n '/^# usage:/,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//' >&2
  exit 2
}
die() {
  echo "submit_eval: $*" >&2
  exit 2
}

shards="" out="" partition="" time_limit="" bin="${OFFNET_BIN:-}" wait=0 timeout=0
while [ $# -gt 0 ]; do
  case "$1" in
    --shards) shards="${2:-}"; shift 2 || die "--shards needs a value" ;;
    --out) out="${2:-}"; shift 2 || die "--out needs a value" ;;
    --partition) partition="${2:-}"; shift 2 || die "--partition needs a value" ;;
    --time) time_limit="${2:-}"; shift 2 || die "--time needs a value" ;;
    --bin) bin="${2:-}"; shift 2 || die "--bin needs a value" ;;
    --wait) wait=1; shift ;;
    --timeout) timeout="${2:-}"; shift 2 || die "--timeout needs a value" ;;
    -h | --help) usage ;;
    --) shift; break ;;
    *) die "unknown option '$1' (expected --shards N --out DIR [...] -- <offnet eval flags>)" ;;
  esac
done
eval_args=("$@")

[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "--shards must be a whole number >= 1 (got '${shards}')"
[ -n "$out" ] || die "--out DIR is required"
[[ "$timeout" =~ ^[0-9]+$ ]] || die "--timeout must be whole seconds (got '$timeout')"
[ ${#eval_args[@]} -gt 0 ] || die "no offnet eval flags after -- (expected at least --data ROOT)"
for a in "${eval_args[@]}"; do
  case "$a" in
    --shard | --shard=* | --shard-count | --shard-count=* | --json | --json=* | --records | \
      --records=* | --resume | --resume=*)
      die "eval flag '$a' is set by eval_array.sbatch per task; leave it out" ;;
  esac
done
command -v sbatch >/dev/null || die "sbatch not found (is this a Slurm submit host? for a local cluster see start_local_cluster.sh)"

# The jobs run elsewhere and later: pin the binary and the output folder to absolute paths.
if [ -z "$bin" ]; then
  bin="$(command -v offnet || true)"
  [ -n "$bin" ] || bin="$HERE/../../build/offnet"
fi
[ -x "$bin" ] || bin="$(command -v "$bin" || true)"
{ [ -n "$bin" ] && [ -x "$bin" ]; } || die "offnet binary not found or not executable (set --bin or OFFNET_BIN)"
bin="$(realpath "$bin")"
mkdir -p "$out/logs"
out="$(realpath "$out")"

common=(--parsable --export=ALL)
[ -n "$partition" ] && common+=(--partition="$partition")
[ -n "$time_limit" ] && common+=(--time="$time_limit")

# eval_array.sbatch adds --data/--split/... from these when set; here the flags come as
# arguments, so an OFFNET_DATA left in the caller's environment must not add a second --data.
unset OFFNET_DATA OFFNET_SPLIT OFFNET_MODEL_ARGS OFFNET_SIZE
export OFFNET_BIN="$bin" OFFNET_OUT="$out"

array_id="$(sbatch "${common[@]}" --array="0-$((shards - 1))" --job-name=offnet-eval \
  --output="$out/logs/shard_%a.log" "$HERE/eval_array.sbatch" "${eval_args[@]}")" ||
  die "sbatch of the eval array failed"
array_id="${array_id%%;*}"  # --parsable prints "id" or "id;cluster"

# The merge job's script is written to DIR, so the run can be merged again by hand.
shard_files=()
for ((i = 0; i < shards; i++)); do shard_files+=("$out/shard_$i.json"); done
{
  echo '#!/usr/bin/env bash'
  echo "# Merges the $shards shards of array job $array_id (written by submit_eval.sh)."
  echo 'set -euo pipefail'
  printf '%q merge' "$bin"
  printf ' %q' "${shard_files[@]}"
  printf ' --json %q >%q.tmp\n' "$out/merged.json" "$out/merged.txt"
  printf 'mv %q.tmp %q\n' "$out/merged.txt" "$out/merged.txt"
  printf 'cat %q\n' "$out/merged.txt"
} >"$out/merge.sh"
chmod +x "$out/merge.sh"
rm -f "$out/merged.json" "$out/merged.txt"  # so a stale merge of an earlier run is never read

# --kill-on-invalid-dep: if a shard fails the merge can never run; cancel it instead of leaving
# it pending forever (on clusters without kill_invalid_depend).
merge_id="$(sbatch "${common[@]}" --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
  --job-name=offnet-merge --ntasks=1 --cpus-per-task=1 --output="$out/logs/merge.log" \
  "$out/merge.sh")" || {
  scancel "$array_id" 2>/dev/null || true
  die "sbatch of the merge job failed (cancelled array job $array_id)"
}
merge_id="${merge_id%%;*}"

echo "submit_eval: array job $array_id ($shards shards), merge job $merge_id; output in $out"
echo "array_job=$array_id"
echo "merge_job=$merge_id"
[ "$wait" -eq 1 ] || exit 0

# ---- --wait: poll scontrol (no accounting database needed) until the merge job ends.
# states JOBID: one "TaskId=State" word per record of the job (an array gives one per task, and
# one for its still-pending tasks); nothing once slurmctld has purged the job (MinJobAge).
states() {
  scontrol -o show job "$1" 2>/dev/null |
    sed -n 's/.*ArrayTaskId=\([^ ]*\).*JobState=\([A-Z_]*\).*/\1=\2/p; t; s/.*JobState=\([A-Z_]*\).*/-=\1/p'
}
failed_word() {  # failed_word STATE: the job ended without success
  case "$1" in
    COMPLETED | PENDING | RUNNING | CONFIGURING | COMPLETING | REQUEUED | REQUEUE_HOLD | \
      REQUEUE_FED | RESIZING | SUSPENDED | STAGE_OUT | SIGNALING | STOPPED | RESV_DEL_HOLD) return 1 ;;
    *) return 0 ;;
  esac
}
report_failed() {  # report_failed ID: name the failed records of job ID, show their logs' tails
  local s task state log what
  for s in $(states "$1"); do
    task="${s%%=*}" state="${s#*=}"
    failed_word "$state" || continue
    if [ "$task" = "-" ]; then
      log="$out/logs/merge.log" what="merge job $1"
    else
      log="$out/logs/shard_$task.log" what="array job $1 task $task"
    fi
    echo "submit_eval: $what: $state (expected COMPLETED); last lines of $log:" >&2
    tail -n 15 "$log" >&2 2>/dev/null || echo "  (no log)" >&2
  done
}

start=$SECONDS
while :; do
  merge_state="$(states "$merge_id" | head -n 1)"
  merge_state="${merge_state#*=}"
  array_states="$(states "$array_id")"
  array_failed=0
  for s in $array_states; do failed_word "${s#*=}" && array_failed=1; done
  if [ "$array_failed" -eq 1 ]; then
    report_failed "$array_id"
    scancel "$merge_id" 2>/dev/null || true
    # The other tasks are left to finish: their records let a resubmission into DIR resume.
    echo "submit_eval: FAILED: a shard of array job $array_id failed; merge job $merge_id cancelled (other tasks still run: scancel $array_id stops them)" >&2
    exit 1
  fi
  case "$merge_state" in
    COMPLETED)
      [ -s "$out/merged.json" ] || {
        echo "submit_eval: FAILED: merge job $merge_id completed but $out/merged.json is missing or empty" >&2
        exit 1
      }
      cat "$out/merged.txt"
      echo "submit_eval: done in $((SECONDS - start)) s: $out/merged.json"
      exit 0
      ;;
    "")
      # Purged already (only after MinJobAge of idle polling): judge by the output.
      if [ -s "$out/merged.json" ] && [ -f "$out/merged.txt" ]; then
        cat "$out/merged.txt"
        exit 0
      fi
      echo "submit_eval: FAILED: merge job $merge_id is gone from slurmctld and $out/merged.json was not written" >&2
      exit 1
      ;;
    *)
      if failed_word "$merge_state"; then
        report_failed "$merge_id"
        echo "submit_eval: FAILED: merge job $merge_id ended $merge_state" >&2
        exit 1
      fi
      ;;
  esac
  if [ "$timeout" -gt 0 ] && [ $((SECONDS - start)) -ge "$timeout" ]; then
    scancel "$array_id" "$merge_id" 2>/dev/null || true
    echo "submit_eval: FAILED: not done after ${timeout}s (array $array_id: ${array_states//$'\n'/ }; merge $merge_id: ${merge_state:-?}); cancelled both" >&2
    exit 1
  fi
  sleep 2
done
