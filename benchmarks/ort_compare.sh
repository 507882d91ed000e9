#!/usr/bin/env bash
# Benchmark (not a test): offnet on the default Vulkan device vs ONNX Runtime's CPU provider
# (onnxruntime-node from npm, 2 intra-op threads) on the same seeded random model at 1280x704,
# exported from our PyTorch definitions, alternating whole runs (each: warm-up, then timed rounds),
# medians and the ratio at the end.
#   benchmarks/ort_compare.sh [BUILD_DIR] [PAIRS] [MODEL]   (default build, 2, offnet-b2)
# MODEL: offnet-b1..b5, sne-roadseg, roadseg-depth or fusenet.
# Needs: node + npm (npm install --ignore-scripts onnxruntime-node into BUILD_DIR/ort), Debian's
# python3-torch for the ONNX export. LP_NATIVE_VECTOR_WIDTH etc. pass through to offnet.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
PAIRS=${2:-2}
MODEL=${3:-offnet-b2}
SECOND=3; case "$MODEL" in roadseg-depth|fusenet) SECOND=1 ;; esac
WORK=$BUILD/ort/$MODEL
mkdir -p "$WORK"
NODE_DIR=$BUILD/ort
if [ ! -d "$NODE_DIR/node_modules/onnxruntime-node" ]; then
  (cd "$NODE_DIR" && npm install --ignore-scripts --no-audit --no-fund onnxruntime-node >/dev/null)
fi
[ -f "$WORK/$MODEL.onnx" ] || /usr/bin/python3 "$ROOT/benchmarks/export_onnx.py" --model "$MODEL" --out "$WORK" >/dev/null
cp "$ROOT/benchmarks/ort_run.js" "$NODE_DIR/ort_run.js"
ours=(); theirs=()
for i in $(seq "$PAIRS"); do
  o=$("$BUILD/offnet" bench --weights "$WORK/weights.pth" --rounds 2 --no-sensor | sed -n 's/.*total (wall): *\([0-9.]*\) ms median.*/\1/p')
  t=$(cd "$NODE_DIR" && node ort_run.js "$WORK/$MODEL.onnx" 3 704 1280 "$SECOND" | sed -n 's/median_ms=\([0-9.]*\).*/\1/p')
  echo "pair $i: offnet ${o} ms   onnxruntime ${t} ms"
  ours+=("$o"); theirs+=("$t")
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
mo=$(median "${ours[@]}"); mt=$(median "${theirs[@]}")
echo "model $MODEL on $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "median: offnet ${mo} ms, onnxruntime ${mt} ms, offnet/onnxruntime = $(awk -v a="$mo" -v b="$mt" 'BEGIN {printf "%.2f", a / b}')x"
