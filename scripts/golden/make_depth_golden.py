#!/usr/bin/python3
"""Golden LiDAR projection and dense depth for KITTI (spec section 4), NumPy float64 + SciPy.

  make_depth_golden.py --velo V.bin --calib C.txt --image I.png --points-out P.npy --dense-out D.npy
    P.npy: Nx4 float32 (scan index, u, v, depth) of the kept points, float64 math then rounded
           half to even (np.round), the spec's reference projection.
    D.npy: HxW float32, SciPy LinearNDInterpolator over (v, u) with fill_value=0 at every pixel.
  --points-in Q.npy (Nx3 float32: u, v, depth, e.g. the C++ projection): interpolate those
    points instead of the script's own, so the triangulation alone is compared.
"""
import argparse
import sys

import cv2
import numpy as np
from scipy.interpolate import LinearNDInterpolator


def read_kitti_calib(path):
    vals = {}
    for line in open(path):
        if ":" in line:
            k, v = line.split(":", 1)
            vals[k.strip()] = v
    def mat(key, n):
        if key not in vals:
            sys.exit(f"{path}: missing {key}")
        a = np.array([float(x) for x in vals[key].split()], dtype=np.float64)
        if a.size != n:
            sys.exit(f"{path}: {key} has {a.size} values, expected {n}")
        return a
    P2 = mat("P2", 12).reshape(3, 4)
    R0 = np.eye(4)
    R0[:3, :3] = mat("R0_rect", 9).reshape(3, 3)
    Tr = np.eye(4)
    Tr[:3, :] = mat("Tr_velo_to_cam", 12).reshape(3, 4)
    return P2, R0, Tr


def project(velo, P2, R0, Tr, w, h):
    pts = np.fromfile(velo, dtype=np.float32).reshape(-1, 4)[:, :3].astype(np.float64)
    idx = np.arange(pts.shape[0])
    keep = pts[:, 0] >= 0
    pts, idx = pts[keep], idx[keep]
    hom = np.hstack([pts, np.ones((pts.shape[0], 1))])
    s_uv = (P2 @ R0 @ Tr @ hom.T).T
    s = s_uv[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.round(s_uv[:, 0] / s) - 1
        v = np.round(s_uv[:, 1] / s) - 1
    ok = (s > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    return np.stack([idx[ok], u[ok], v[ok], s[ok]], axis=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--velo", required=True)
    ap.add_argument("--calib", required=True)
    ap.add_argument("--image", required=True, help="image whose size bounds the projection")
    ap.add_argument("--points-in")
    ap.add_argument("--points-out")
    ap.add_argument("--dense-out")
    args = ap.parse_args()
    img = cv2.imread(args.image, cv2.IMREAD_UNCHANGED)
    if img is None:
        sys.exit(f"{args.image}: cannot read")
    h, w = img.shape[:2]
    proj = project(args.velo, *read_kitti_calib(args.calib), w, h)
    if args.points_out:
        np.save(args.points_out, proj.astype(np.float32))
    if args.dense_out:
        if args.points_in:
            q = np.load(args.points_in).astype(np.float64)
            uv_d = q[:, 0], q[:, 1], q[:, 2]
        else:
            uv_d = proj[:, 1], proj[:, 2], proj[:, 3]
        u, v, d = uv_d
        f = LinearNDInterpolator(np.stack([v, u], axis=1), d, fill_value=0)
        gv, gu = np.mgrid[0:h, 0:w]
        dense = f(np.stack([gv.ravel(), gu.ravel()], axis=1)).reshape(h, w)
        np.save(args.dense_out, dense.astype(np.float32))


if __name__ == "__main__":
    main()
