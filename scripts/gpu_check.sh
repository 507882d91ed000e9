#!/usr/bin/env bash
# gpu_check.sh: one prepared run on a machine with a real GPU Vulkan driver (issue 17), within a
# time budget (default 570 s, under a 10-minute call), printing one summary table at the end:
#   1. offnet devices (and --json), picking the GPU (the first device that is not a CPU)
#   2. the fast test suite on that device (OFFNET_TEST_DEVICE; validation layers on)
#   3. the full-size (1280x704) parity of every model on the device (the GPU tests of tests/full/)
#   4. offnet bench for every model at 1280x704, fp32 and --fp16-storage (FuseNet has no fp16),
#      and the CNNs again with OFFNET_CONV3X3=direct (no Winograd convs)
#   5. offnet validate of every network on the device as a portability report (JSON + HTML)
# Each step gets what is left of the budget (steps 2-3 at most a share of it) and is marked
# "timeout" if it runs out; a step that cannot start is "skipped". Exit 1 if any step failed.
#
#   scripts/gpu_check.sh [--out DIR] [--budget-s S] [--device N] [--size WxH] [--rounds N]
#                        [--tests REGEX] [--allow-cpu]
# --allow-cpu runs it on lavapipe (to rehearse the script on a machine without a GPU; pair it
# with a small --size and --tests). OFFNET names the binary (default build/offnet); the build
# folder must hold the test binaries (scripts/build.sh).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=$repo/build/gpu-check budget=570 device='' size=1280x704 rounds=5 tests='' allow_cpu=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --budget-s) budget=$2; shift 2 ;;
    --device) device=$2; shift 2 ;;
    --size) size=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --tests) tests=$2; shift 2 ;;
    --allow-cpu) allow_cpu=1; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "gpu_check: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
offnet=${OFFNET:-$repo/build/offnet}
[[ -x $offnet ]] || { echo "gpu_check: $offnet not built (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"
start=$(date +%s)
left() { echo $((budget - ($(date +%s) - start))); }
summary=()
failed=0
# step NAME MAX_SECONDS COMMAND...: runs it under the smaller of MAX_SECONDS and the budget left,
# output to $out/NAME.log, and adds a summary row.
step() {
  local name=$1 max=$2; shift 2
  local t0 rc=0 limit
  limit=$(left); [[ $max -lt $limit ]] && limit=$max
  if [[ $limit -lt 10 ]]; then summary+=("$(printf '%-28s %-8s %6s  %s' "$name" skipped - "budget spent")"); return 0; fi
  t0=$(date +%s)
  timeout --kill-after=10 "$limit" "$@" >"$out/$name.log" 2>&1 || rc=$?
  local status=ok
  if [[ $rc -eq 124 || $rc -eq 137 ]]; then status=timeout; failed=1
  elif [[ $rc -ne 0 ]]; then status="fail($rc)"; failed=1; fi
  summary+=("$(printf '%-28s %-8s %6s  %s' "$name" "$status" $(($(date +%s) - t0)) "${note:-}")")
  note=
}

# 1. The device.
"$offnet" devices --json >"$out/devices.json"
"$offnet" devices | tee "$out/devices.txt"
if [[ -z $device ]]; then
  device=$(/usr/bin/python3 -c '
import json, sys
ds = json.load(open(sys.argv[1]))
ds = ds["devices"] if isinstance(ds, dict) else ds
gpus = [d for d in ds if d["type"] != "cpu"]
print(gpus[0]["index"] if gpus else (ds[0]["index"] if ds and sys.argv[2] == "1" else ""))' "$out/devices.json" "$allow_cpu")
fi
[[ $device =~ ^[0-9]+$ ]] || [[ -z $device ]] || { echo "gpu_check: --device takes an index of offnet devices" >&2; exit 2; }
[[ -n $device ]] || { echo "gpu_check: no GPU among the Vulkan devices (lavapipe only: --allow-cpu to rehearse)" >&2; exit 2; }
name=$("$offnet" devices | sed -n "s/^\[$device\] //p")
if [[ $name == llvmpipe* && $allow_cpu != 1 ]]; then
  echo "gpu_check: device $device is lavapipe, not a GPU (--allow-cpu to rehearse on it)" >&2; exit 2
fi
echo "gpu_check: device [$device] $name; budget ${budget}s; outputs in $out"
summary+=("$(printf '%-28s %-8s %6s  %s' devices ok 0 "[$device] $name")")
export OFFNET_TEST_DEVICE=$device OFFNET_VALIDATE=1
jobs=$(nproc); [[ $jobs -gt 8 ]] && jobs=8

# 2-3. The suites (the tests choose the device from OFFNET_TEST_DEVICE; tests that run only the
# CPU reference at full size are left out: they say nothing about the GPU and take minutes).
# The Portability tests run lavapipe children by design (--lavapipe-widths): step 5 is this device's report.
filter=(-E '^Portability\.'); [[ -n $tests ]] && filter=(-R "$tests")
note="ctest -L fast -j$jobs"
step fast-suite $(($(left) * 45 / 100)) ctest --test-dir "$repo/build" -L fast -j"$jobs" --output-on-failure "${filter[@]}"
note="ctest -L full, GPU tests"
full=(-R "Gpu"); [[ -n $tests ]] && full=(-R "$tests")
step full-size-parity $(($(left) * 45 / 100)) ctest --test-dir "$repo/build" -L full -j2 --output-on-failure "${full[@]}"

# 4. Every model at --size, fp32 and fp16 storage.
for model in b2 sne-roadseg fusenet; do
  for storage in fp32 fp16; do
    [[ $model == fusenet && $storage == fp16 ]] && continue
    extra=(); [[ $storage == fp16 ]] && extra=(--fp16-storage)
    step "bench-$model-$storage" 120 "$offnet" bench --variant "$model" --size "$size" --device "$device" \
      --rounds "$rounds" --no-sensor --json "$out/bench-$model-$storage.json" "${extra[@]}"
  done
done

# 4b. The CNNs with every 3x3 conv an implicit GEMM: the baseline of their Winograd convs.
for model in sne-roadseg fusenet; do
  step "bench-$model-direct" 120 env OFFNET_CONV3X3=direct "$offnet" bench --variant "$model" --size "$size" \
    --device "$device" --rounds "$rounds" --no-sensor --json "$out/bench-$model-direct.json"
done

# 5. The portability report of every network on this device.
step validate 300 "$offnet" validate --device "$device" --models b2,sne-roadseg,fusenet --size 320x192 \
  --storages auto --json "$out/validate.json" --html "$out/validate.html"

# The summary: each step, then the figures of each bench.
echo
echo "gpu_check summary: [$device] $name, $(($(date +%s) - start)) s of ${budget}s"
printf '%-28s %-8s %6s  %s\n' step status seconds note
printf '%s\n' "${summary[@]}"
echo
printf '%-14s %-6s %10s %8s %14s\n' model storage "ms/frame" fps "device MiB"
for f in "$out"/bench-*.json; do
  [[ -f $f ]] || continue
  /usr/bin/python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
peak = r.get("peak_device_bytes")
print("%-14s %-6s %10.2f %8.1f %14s" % (r["variant"], sys.argv[2], r["median_ms"], r["fps"],
      "%.1f" % (peak / 1048576) if peak else "-"))' "$f" "$(basename "$f" .json | sed 's/.*-//')"
done
grep -h "tests passed\|tests failed" "$out"/fast-suite.log "$out"/full-size-parity.log 2>/dev/null || true
exit $failed
