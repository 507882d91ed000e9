#!/usr/bin/env bash
# CI test of sharded evaluation with GNU parallel, the recipe for machines without a scheduler:
#   parallel --sshloginfile hosts.txt --jobs 1 BIN eval --shard {}/3 ... ::: 0 1 2
#   BIN merge shard_*.json --json merged.json
# Here hosts.txt holds only ":" (GNU parallel's name for this machine), so the recipe runs
# exactly as written for several machines, with every shard local. Scores the testing split of
# DATA_ROOT in 3 shards and once unsharded and checks that the merged confusion matrix equals the
# unsharded one exactly, as do accuracy, precision, recall, F-score and IoU (and that the shards'
# own confusions add up to it). Installs GNU parallel (Debian package parallel) when missing.
#
# usage: tests/cluster/test_parallel.sh BIN DATA_ROOT
#   BIN        the offnet binary (e.g. build/offnet)
#   DATA_ROOT  an ORFD root with a testing split
# Environment: KEEP=1 keeps the work folder. Prints PASS or FAIL; exits non-zero on failure.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 BIN DATA_ROOT" >&2
  exit 2
fi
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd -P)"
BIN="$(realpath "$1")"
DATA="$(realpath "$2")"
[ -x "$BIN" ] || { echo "test_parallel: FAIL: $BIN is not an executable offnet binary" >&2; exit 1; }
[ -d "$DATA/testing" ] || { echo "test_parallel: FAIL: $DATA has no testing split folder" >&2; exit 1; }

if ! command -v parallel >/dev/null || ! parallel --version 2>/dev/null | grep -q "GNU parallel"; then
  echo "test_parallel: installing GNU parallel"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends parallel >/dev/null
fi

WORK="$(mktemp -d /tmp/offnet-test-parallel.XXXXXX)"
OUT="$WORK/sharded"
mkdir -p "$OUT"
t0=$SECONDS
status=1
finish() {
  if [ "$status" -eq 0 ]; then
    echo "test_parallel: PASS ($((SECONDS - t0)) s)"
    [ "${KEEP:-0}" = 1 ] || rm -rf "$WORK"
  else
    echo "test_parallel: FAIL ($((SECONDS - t0)) s); work folder kept: $WORK" >&2
  fi
}
trap finish EXIT

EVAL=(--data "$DATA" --split testing --model geometric --size 320x160)

echo "test_parallel: unsharded eval"
t=$SECONDS
"$BIN" eval "${EVAL[@]}" --json "$WORK/single.json" >"$WORK/single.txt" 2>&1 || {
  cat "$WORK/single.txt" >&2
  echo "test_parallel: unsharded '$BIN eval' failed" >&2
  exit 1
}
echo "test_parallel: unsharded eval took $((SECONDS - t)) s"

# One login a line; ":" is this machine. With real machines: one "user@host" line each (a
# "N/host" prefix sets that host's job count), BIN, DATA and OUT on a shared file system.
echo ":" >"$WORK/hosts.txt"

echo "test_parallel: 3 shards through parallel --sshloginfile"
t=$SECONDS
# --jobs 1: one shard at a time per machine (each eval uses the whole device); --halt: the first
# failing shard stops the run; the joblog says which shard failed with what exit status.
# -q quotes the command for the (remote) shell, so paths with spaces survive.
if ! parallel --will-cite --sshloginfile "$WORK/hosts.txt" --jobs 1 --halt now,fail=1 \
  --joblog "$WORK/joblog.txt" --tag -q \
  "$BIN" eval "${EVAL[@]}" --shard {}/3 --resume "$OUT/shard_{}.jsonl" --json "$OUT/shard_{}.json" \
  ::: 0 1 2 >"$WORK/parallel.txt" 2>&1; then
  tail -n 30 "$WORK/parallel.txt" >&2
  cat "$WORK/joblog.txt" >&2 || true
  echo "test_parallel: parallel run of the 3 shards failed (expected exit status 0 for each)" >&2
  exit 1
fi
"$BIN" merge "$OUT"/shard_{0,1,2}.json --json "$OUT/merged.json" >"$OUT/merged.txt" 2>&1 || {
  cat "$OUT/merged.txt" >&2
  echo "test_parallel: '$BIN merge' of the 3 shard JSONs failed" >&2
  exit 1
}
cat "$OUT/merged.txt"
echo "test_parallel: sharded run (3 shards + merge) took $((SECONDS - t)) s"

python3 "$REPO/tests/cluster/compare_merged.py" test_parallel "$WORK/single.json" "$OUT/merged.json" "$OUT"/shard_{0,1,2}.json
status=0
