#!/usr/bin/env bash
# CI test of sharded evaluation on Slurm: starts a one-node local cluster
# (scripts/cluster/start_local_cluster.sh), scores the testing split of DATA_ROOT in 3 shards with
# scripts/cluster/submit_eval.sh --wait (an array job and a dependent `offnet merge` job), scores
# it once unsharded, and checks that the merged confusion matrix equals the unsharded one exactly,
# as do accuracy, precision, recall, F-score and IoU (and that the 3 shards' own confusions add
# up to it, so the shards split the frames with none lost or doubled). The geometric baseline at
# 320x160 keeps it to seconds. Stops the cluster at the end, pass or fail.
#
# usage: tests/cluster/test_slurm.sh BIN DATA_ROOT
#   BIN        the offnet binary (e.g. build/offnet)
#   DATA_ROOT  an ORFD root with a testing split, e.g. from
#              scripts/golden/make_synthetic_orfd.py --out /tmp/synth --splits testing ...
# Needs root (the cluster's daemons). Environment: OFFNET_SLURM_PORT (default 6837, away from a
# local cluster a user may run on the default 6817), KEEP=1 keeps the work folder.
# Prints PASS or FAIL; exits non-zero on failure.
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 BIN DATA_ROOT" >&2
  exit 2
fi
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd -P)"
BIN="$(realpath "$1")"
DATA="$(realpath "$2")"
[ -x "$BIN" ] || { echo "test_slurm: FAIL: $BIN is not an executable offnet binary" >&2; exit 1; }
[ -d "$DATA/testing" ] || { echo "test_slurm: FAIL: $DATA has no testing split folder" >&2; exit 1; }

WORK="$(mktemp -d /tmp/offnet-test-slurm.XXXXXX)"
CLUSTER="$WORK/cluster"
export OFFNET_SLURM_PORT="${OFFNET_SLURM_PORT:-6837}"
export SLURM_CONF="$CLUSTER/slurm.conf"
t0=$SECONDS
status=1
finish() {
  "$REPO/scripts/cluster/stop_local_cluster.sh" "$CLUSTER" >/dev/null 2>&1 || true
  if [ "$status" -eq 0 ]; then
    echo "test_slurm: PASS ($((SECONDS - t0)) s)"
    [ "${KEEP:-0}" = 1 ] || rm -rf "$WORK"
  else
    echo "test_slurm: FAIL ($((SECONDS - t0)) s); work folder kept: $WORK (cluster logs in $CLUSTER/log)" >&2
  fi
}
trap finish EXIT

EVAL=(--data "$DATA" --split testing --model geometric --size 320x160)

echo "test_slurm: starting the local cluster in $CLUSTER (port $OFFNET_SLURM_PORT)"
"$REPO/scripts/cluster/start_local_cluster.sh" "$CLUSTER"

echo "test_slurm: unsharded eval"
t=$SECONDS
"$BIN" eval "${EVAL[@]}" --json "$WORK/single.json" >"$WORK/single.txt" 2>&1 || {
  cat "$WORK/single.txt" >&2
  echo "test_slurm: unsharded '$BIN eval' failed" >&2
  exit 1
}
echo "test_slurm: unsharded eval took $((SECONDS - t)) s"

echo "test_slurm: 3 shards through submit_eval.sh --wait"
t=$SECONDS
"$REPO/scripts/cluster/submit_eval.sh" --shards 3 --out "$WORK/sharded" --bin "$BIN" \
  --wait --timeout 90 -- "${EVAL[@]}"
echo "test_slurm: sharded run (submit to merged) took $((SECONDS - t)) s"

python3 "$REPO/tests/cluster/compare_merged.py" test_slurm "$WORK/single.json" "$WORK/sharded/merged.json" "$WORK"/sharded/shard_{0,1,2}.json
status=0
