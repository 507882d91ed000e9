#!/usr/bin/env bash
# Benchmark (not a test): offnet on the default Vulkan device vs ONNX Runtime's CPU provider
# (onnxruntime-node from npm, 2 intra-op threads) on the same random MiT-b2 OFF-Net at 1280x704,
# alternating whole runs (each: warm-up, then timed rounds), medians and the ratio at the end.
#   benchmarks/ort_compare.sh [BUILD_DIR] [PAIRS]      (default build, 2)
# Needs: node + npm (npm install --ignore-scripts onnxruntime-node into BUILD_DIR/ort), Debian's
# python3-torch for the ONNX export. LP_NATIVE_VECTOR_WIDTH etc. pass through to offnet.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
PAIRS=${2:-2}
WORK=$BUILD/ort
mkdir -p "$WORK"
if [ ! -d "$WORK/node_modules/onnxruntime-node" ]; then
  (cd "$WORK" && npm install --ignore-scripts --no-audit --no-fund onnxruntime-node >/dev/null)
fi
[ -f "$WORK/offnet_b2.onnx" ] || /usr/bin/python3 "$ROOT/benchmarks/export_onnx.py" --out "$WORK" >/dev/null 2>&1
cp "$ROOT/benchmarks/ort_run.js" "$WORK/ort_run.js"
ours=(); theirs=()
for i in $(seq "$PAIRS"); do
  o=$("$BUILD/offnet" bench --weights "$WORK/weights.pth" --rounds 2 | sed -n 's/.*total (wall): *\([0-9.]*\) ms median.*/\1/p')
  t=$(cd "$WORK" && node ort_run.js offnet_b2.onnx 3 | sed -n 's/median_ms=\([0-9.]*\).*/\1/p')
  echo "pair $i: offnet ${o} ms   onnxruntime ${t} ms"
  ours+=("$o"); theirs+=("$t")
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
mo=$(median "${ours[@]}"); mt=$(median "${theirs[@]}")
echo "median: offnet ${mo} ms, onnxruntime ${mt} ms, offnet/onnxruntime = $(awk -v a="$mo" -v b="$mt" 'BEGIN {printf "%.2f", a / b}')x"
