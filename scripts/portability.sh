#!/usr/bin/env bash
# portability.sh [OUT] [-- validate flags]: the portability report on two real drivers of this
# machine, and what changed between them:
#   OUT/system.{json,html}    the system's lavapipe (Debian 12: Mesa 22.3.6)
#   OUT/backport.{json,html}  bookworm-backports' lavapipe (Mesa 25.x, fetched by
#                             scripts/fetch_backport_mesa.sh into build/mesa-backport)
#   OUT/compare.{txt,json}    offnet validate --compare system.json backport.json
# Each report is `offnet validate --all-devices --lavapipe-widths 128,256,512` (every op of every
# network at 1280x704, fp32 and fp16; validation layers on). Flags after `--` go to both
# validate runs (e.g. `-- --size 320x192 --models b2` for a quicker report; PORTABILITY_WIDTHS=256
# for one width). Exit 1 if either
# driver fails a cell or the newer one regresses; OFFNET names the binary (default build/offnet).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=$repo/build/portability
if [[ $# -gt 0 && $1 != -- ]]; then out=$1; shift; fi
if [[ ${1:-} == -- ]]; then shift; fi
offnet=${OFFNET:-$repo/build/offnet}
[[ -x $offnet ]] || { echo "portability: $offnet not built (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"
"$repo/scripts/fetch_backport_mesa.sh" "$repo/build/mesa-backport" >"$out/fetch.log" 2>&1 ||
  { cat "$out/fetch.log" >&2; exit 2; }
# Mesa 25 keeps compiled shaders in ~/.cache; a private cache keeps runs independent of earlier ones
# (device times are unaffected either way: they time execution, not compilation).
export MESA_SHADER_CACHE_DIR=$out/mesa-shader-cache
export OFFNET_VALIDATE=${OFFNET_VALIDATE:-1}
status=0
for driver in system backport; do
  rm -f "$out/$driver.json" "$out/$driver.html"  # never compare a report left by an earlier run
  echo "=== $driver lavapipe"
  (
    if [[ $driver == backport ]]; then
      # shellcheck source=/dev/null
      . "$repo/build/mesa-backport/env.sh"  # VK_ICD_FILENAMES (and LD_LIBRARY_PATH if it needs one)
    else
      export VK_ICD_FILENAMES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
    fi
    "$offnet" validate --all-devices --lavapipe-widths "${PORTABILITY_WIDTHS:-128,256,512}" \
      --json "$out/$driver.json" --html "$out/$driver.html" "$@"
  ) || status=1
  [[ -f $out/$driver.json ]] || exit 1
done
echo "=== what changed from the system's driver to the backport"
"$offnet" validate --compare "$out/system.json" "$out/backport.json" --json "$out/compare.json" |
  tee "$out/compare.txt" || status=1
echo "portability: reports in $out (system.html, backport.html, compare.txt)"
exit $status
