#!/usr/bin/env bash
# portability.sh [OUT] [-- validate flags]: the portability report on three Vulkan drivers of this
# machine, and what changed between them:
#   OUT/system.{json,html}       the system's lavapipe (Debian 12: Mesa 22.3.6)
#   OUT/backport.{json,html}     bookworm-backports' lavapipe (Mesa 25.x, fetched by
#                                scripts/ci/fetch_backport_mesa.sh into build/mesa-backport)
#   OUT/swiftshader.{json,html}  Google's SwiftShader from Debian's chromium package, independent
#                                of Mesa, at the spec's minimum texel limit
#   OUT/compare.{txt,json}       offnet validate --compare system.json backport.json
#   OUT/swiftshader-compare.{txt,json}
#                                offnet validate --compare system.json swiftshader.json
#                                --across-drivers (paired by storage; SwiftShader has no fp16)
# Each lavapipe report is `offnet validate --all-devices --lavapipe-widths 128,256,512`, the
# SwiftShader one `offnet validate --all-devices` (every op of every network at 1280x704, fp32 and
# fp16 where the device has it; validation layers on). Flags after `--` go to every validate run
# (e.g. `-- --size 320x192 --models b2` for a quicker report; PORTABILITY_WIDTHS=256 for one
# width; PORTABILITY_DRIVERS="system swiftshader" for a subset). Exit 1 if a driver fails a cell,
# the backport regresses or SwiftShader fails a cell lavapipe passes; OFFNET names the binary
# (default build/offnet).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=$repo/build/portability
if [[ $# -gt 0 && $1 != -- ]]; then out=$1; shift; fi
if [[ ${1:-} == -- ]]; then shift; fi
offnet=${OFFNET:-$repo/build/offnet}
[[ -x $offnet ]] || { echo "portability: $offnet not built (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"
drivers=${PORTABILITY_DRIVERS:-system backport swiftshader}
swiftshader_icd=/usr/lib/chromium/vk_swiftshader_icd.json
for driver in $drivers; do
  case $driver in
    system | backport) ;;
    swiftshader) [[ -f $swiftshader_icd ]] ||
      { echo "portability: $swiftshader_icd missing (apt-get install chromium)" >&2; exit 2; } ;;
    *) echo "portability: unknown driver '$driver' in PORTABILITY_DRIVERS (system, backport, swiftshader)" >&2
       exit 2 ;;
  esac
done
if [[ " $drivers " == *" backport "* ]]; then
  "$repo/scripts/ci/fetch_backport_mesa.sh" "$repo/build/mesa-backport" >"$out/fetch.log" 2>&1 ||
    { cat "$out/fetch.log" >&2; exit 2; }
fi
# Mesa 25 keeps compiled shaders in ~/.cache; a private cache keeps runs independent of earlier ones
# (device times are unaffected either way: they time execution, not compilation).
export MESA_SHADER_CACHE_DIR=$out/mesa-shader-cache
export OFFNET_VALIDATE=${OFFNET_VALIDATE:-1}
status=0
for driver in $drivers; do
  rm -f "$out/$driver.json" "$out/$driver.html"  # never compare a report left by an earlier run
  echo "=== $driver"
  (
    widths=(--lavapipe-widths "${PORTABILITY_WIDTHS:-128,256,512}")
    case $driver in
      backport)
        # shellcheck source=/dev/null
        . "$repo/build/mesa-backport/env.sh" ;;  # VK_ICD_FILENAMES (and LD_LIBRARY_PATH if it needs one)
      system) export VK_ICD_FILENAMES=/usr/share/vulkan/icd.d/lvp_icd.$(uname -m).json ;;
      swiftshader) export VK_ICD_FILENAMES=$swiftshader_icd; widths=() ;;
    esac
    "$offnet" validate --all-devices "${widths[@]}" --json "$out/$driver.json" --html "$out/$driver.html" "$@"
  ) || status=1
  [[ -f $out/$driver.json ]] || exit 1
done
has() { [[ " $drivers " == *" $1 "* ]]; }
if has system && has backport; then
  echo "=== what changed from the system's driver to the backport"
  "$offnet" validate --compare "$out/system.json" "$out/backport.json" --json "$out/compare.json" |
    tee "$out/compare.txt" || status=1
fi
if has system && has swiftshader; then
  echo "=== what differs from the system's lavapipe to SwiftShader"
  "$offnet" validate --compare "$out/system.json" "$out/swiftshader.json" --across-drivers \
    --json "$out/swiftshader-compare.json" >"$out/swiftshader-compare.txt" || status=1
  # Every time differs between two drivers; the summary and the accuracy changes are the news.
  grep -v "  change  .* \(slower\|faster\)  " "$out/swiftshader-compare.txt" || true
fi
echo "portability: reports in $out (${drivers// /.html, }.html, compare.txt, swiftshader-compare.txt)"
exit $status
