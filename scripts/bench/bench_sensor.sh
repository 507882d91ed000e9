#!/bin/bash
# Benchmark (not a test): `offnet depth` + `offnet normals` on one 1280x720 ORFD-sized frame
# against the SciPy/PyTorch reference doing the same (NumPy float64 projection + SciPy
# LinearNDInterpolator for dense depth, scripts/golden/make_sne_golden.py for SNE), wall time per
# process, best of N runs. Prints both and the ratio.
#
# The bundled ORFD examples have no LiDAR scans, so the scan is SYNTHESIZED: an ORFD-like
# 40-ring spinning LiDAR (elevations -25..+15 deg, 0.2 deg azimuth steps, 72k points, 5 floats
# per point) ray-cast against a ground plane 1.8 m below, a few boxes and a far wall, expressed in
# the LiDAR frame of the real calibration data/orfd-examples/y0613_1242/calib/1623721491895.txt.
#
#   scripts/bench/bench_sensor.sh [BUILD_DIR] [RUNS]     (default build, 3)
#   OFFNET_DEVICE=SEL picks the Vulkan device (offnet devices); PYTHON=/usr/bin/python3.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${1:-$ROOT/build}
RUNS=${2:-3}
PY=${PYTHON:-/usr/bin/python3}
CLI=$BUILD/offnet
CALIB=$ROOT/data/orfd-examples/y0613_1242/calib/1623721491895.txt
[ -x "$CLI" ] || { echo "bench_sensor: $CLI not built (cmake --build $BUILD)" >&2; exit 1; }
$PY -c 'import numpy, scipy, torch, cv2' 2>/dev/null || { echo "bench_sensor: $PY lacks numpy/scipy/torch/cv2" >&2; exit 1; }
WORK=$(mktemp -d "${TMPDIR:-/tmp}/offnet_bench_XXXXXX")
trap 'rm -rf "$WORK"' EXIT
DEV=()
[ -n "${OFFNET_DEVICE:-}" ] && DEV=(--device "$OFFNET_DEVICE")

# ---- synthetic scan
$PY - "$CALIB" "$WORK/scan.bin" <<'PYEOF'
import sys
import numpy as np
calib, out = sys.argv[1], sys.argv[2]
vals = {}
for line in open(calib):
    if ":" in line:
        k, v = line.split(":", 1)
        vals[k.strip()] = np.array([float(x) for x in v.split()])
R = vals["lidar_R"].reshape(3, 3); T = vals["lidar_T"]
rng = np.random.default_rng(1)
elev = np.deg2rad(np.linspace(-25, 15, 40))
azim = np.deg2rad(np.arange(0, 360, 0.2))
E, A = np.meshgrid(elev, azim, indexing="ij")
d = np.stack([np.cos(E) * np.sin(A), np.cos(E) * np.cos(A), np.sin(E)], -1).reshape(-1, 3)  # car frame: y forward, z up
t = np.full(d.shape[0], 60.0)                        # far wall / vegetation at 60 m
down = d[:, 2] < -1e-6
t[down] = np.minimum(t[down], 1.8 / -d[down, 2])     # ground plane z = -1.8
for cx, cy, sx, sy, h in [(3, 12, 2, 4, 1.6), (-6, 20, 3, 3, 2.5), (8, 30, 4, 2, 1.2)]:  # boxes on the ground
    lo = np.array([cx - sx / 2, cy - sy / 2, -1.8]); hi = np.array([cx + sx / 2, cy + sy / 2, -1.8 + h])
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - 0) / d; t1 = (hi - 0) / d
    tn = np.nanmax(np.minimum(t0, t1), 1); tf = np.nanmin(np.maximum(t0, t1), 1)
    hit = (tn <= tf) & (tn > 0)
    t[hit] = np.minimum(t[hit], tn[hit])
t *= 1 + rng.normal(0, 0.002, t.shape)               # range noise
p_car = d * t[:, None]
p_lidar = (p_car - T) @ R                            # inverse of p_car = R p + T (R orthonormal)
rec = np.zeros((p_lidar.shape[0], 5), np.float32)
rec[:, :3] = p_lidar
rec[:, 3] = rng.uniform(0, 255, p_lidar.shape[0])
rec[:, 4] = np.repeat(np.arange(40), azim.size)
rec.tofile(out)
PYEOF

# ---- the reference: NumPy + SciPy dense depth, then make_sne_golden.py
cat > "$WORK/ref_depth.py" <<'PYEOF'
import sys
import cv2
import numpy as np
from scipy.interpolate import LinearNDInterpolator
scan, calib, sparse_png, dense_png = sys.argv[1:5]
W, H = 1280, 720
vals = {}
for line in open(calib):
    if ":" in line:
        k, v = line.split(":", 1)
        vals[k.strip()] = np.array([float(x) for x in v.split()])
K = vals["cam_K"].reshape(3, 3); RT = vals["cam_RT"].reshape(4, 4)
R = vals["lidar_R"].reshape(3, 3); T = vals["lidar_T"]
p = np.fromfile(scan, dtype=np.float32).reshape(-1, 5)[:, :3].astype(np.float64)
car = p @ R.T + T
car = car[car[:, 1] >= 0]
cam = car @ RT[:3, :3].T + RT[:3, 3]
s_uv = cam @ K.T
s = s_uv[:, 2]
with np.errstate(divide="ignore", invalid="ignore"):
    u = np.round(s_uv[:, 0] / s) - 1; v = np.round(s_uv[:, 1] / s) - 1
ok = (s > 0) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
u, v, s = u[ok].astype(int), v[ok].astype(int), s[ok]
sparse = np.full((H, W), np.inf); np.minimum.at(sparse, (v, u), s); sparse[np.isinf(sparse)] = 0
vv, uu = np.nonzero(sparse)
interp = LinearNDInterpolator(np.stack([vv, uu], 1), sparse[vv, uu], fill_value=0)
gv, gu = np.mgrid[0:H, 0:W]
dense = interp(gv.ravel(), gu.ravel()).reshape(H, W)
png = lambda d: np.clip(np.round(d * 256), 0, 65535).astype(np.uint16)
cv2.imwrite(sparse_png, png(sparse)); cv2.imwrite(dense_png, png(dense))
PYEOF

best() {  # best wall time in ms of RUNS runs of "$@"
    local b=""
    for _ in $(seq "$RUNS"); do
        local t0 t1
        t0=$(date +%s%N); "$@" >/dev/null; t1=$(date +%s%N)
        local ms=$(( (t1 - t0) / 1000000 ))
        if [ -z "$b" ] || [ "$ms" -lt "$b" ]; then b=$ms; fi
    done
    echo "$b"
}

echo "frame: synthetic ORFD-like scan, $(( $(stat -c %s "$WORK/scan.bin") / 20 )) points, 1280x720, calib $CALIB"
echo "offnet device: $("$CLI" depth --lidar "$WORK/scan.bin" --calib "$CALIB" --sparse "$WORK/s.png" --dense "$WORK/d.png" "${DEV[@]}" | head -1)"
OD=$(best "$CLI" depth --quiet --lidar "$WORK/scan.bin" --calib "$CALIB" --sparse "$WORK/s.png" --dense "$WORK/d.png" "${DEV[@]}")
ON=$(best "$CLI" normals --quiet --depth "$WORK/d.png" --calib "$CALIB" --out "$WORK/n.npy" "${DEV[@]}")
RD=$(best $PY "$WORK/ref_depth.py" "$WORK/scan.bin" "$CALIB" "$WORK/rs.png" "$WORK/rd.png")
RN=$(best $PY "$ROOT/scripts/golden/make_sne_golden.py" --depth "$WORK/d.png" --scale 256 --orfd-calib "$CALIB" --out "$WORK/rn.npy")
echo "in-process stages of one offnet run:"
"$CLI" depth --lidar "$WORK/scan.bin" --calib "$CALIB" --sparse "$WORK/s.png" --dense "$WORK/d.png" "${DEV[@]}" | tail -n +2
"$CLI" normals --depth "$WORK/d.png" --calib "$CALIB" --out "$WORK/n.npy" "${DEV[@]}" | tail -n +2
printf '%-34s %8s %8s\n' "wall time, best of $RUNS (ms)" offnet reference
printf '%-34s %8d %8d\n' "depth (sparse + dense)" "$OD" "$RD"
printf '%-34s %8d %8d\n' "normals (SNE)" "$ON" "$RN"
printf '%-34s %8d %8d\n' "total" $((OD + ON)) $((RD + RN))
$PY -c "print('ratio reference / offnet: %.2fx' % (($RD + $RN) / max(1, $OD + $ON)))"
$PY - "$WORK" <<'PYEOF'
import sys, cv2, numpy as np
w = sys.argv[1]
a = cv2.imread(w + "/d.png", cv2.IMREAD_UNCHANGED).astype(float); b = cv2.imread(w + "/rd.png", cv2.IMREAD_UNCHANGED).astype(float)
s1 = cv2.imread(w + "/s.png", cv2.IMREAD_UNCHANGED).astype(float); s2 = cv2.imread(w + "/rs.png", cv2.IMREAD_UNCHANGED).astype(float)
cov = (a > 0) | (b > 0)
print("check: sparse pixels equal %.4f%%; dense within 1 cm on %.3f%% of %d covered px (Delaunay ties differ, see tests)"
      % (100 * np.mean(s1 == s2), 100 * np.mean(np.abs(a - b)[cov] <= 2.56), cov.sum()))
PYEOF
