#!/usr/bin/python3
"""Golden SNE normals (spec section 3) in PyTorch float32 with natural IEEE semantics.

Independent of the C++ reference: it follows the published sne_model.py (ORFD's copy, the one
OFF-Net was trained with; with --mask-y SNE-RoadSeg's original) step by step, inf/NaN left to
propagate, NaNs replaced exactly where the published code replaces them. Writes a 3xHxW float32
.npy (nx, ny, nz).

  make_sne_golden.py --depth D.png --scale 256 --orfd-calib C.txt --out N.npy          (cy - 8)
  make_sne_golden.py --depth D.png --scale 1000 --fx .. --fy .. --cx .. --cy .. --no-shift-cy --out N.npy
  Default: Gu, Gv and the neighbour differences with F.conv2d and 3x3 kernels, as published (its
  zero kernel taps multiply inf, giving NaN, so every pixel with a zero-depth pixel anywhere in its
  3x3 window ends as the (0, 0, -1) fallback).
  --two-tap: the engine's earlier reading, D(v,u+1) - D(v,u-1) etc. and plain differences.
  --mask-y: SNE-RoadSeg's original `Z[Y <= 0] = 0; Y[Y <= 0] = 0` (KITTI road; ORFD's copy omits it).
"""
import argparse
import sys

import cv2
import numpy as np
import torch
import torch.nn.functional as F


def read_orfd_K(path):
    for line in open(path):
        if line.split(":")[0].strip() == "cam_K":
            k = [float(x) for x in line.split(":", 1)[1].split()]
            return k[0], k[4], k[2], k[5]
    sys.exit(f"{path}: no cam_K")


def sne(Z, fx, fy, cx, cy, two_tap=False, mask_y=False):
    f32 = lambda x: torch.tensor(np.float32(x))
    fx, fy, cx, cy = f32(fx), f32(fy), f32(cx), f32(cy)
    h, w = Z.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    Z = Z.clone()
    Y = Z * (v - cy) / fx  # sic: fx
    X = Z * (u - cx) / fx
    if mask_y:  # SNE-RoadSeg's sne_model.py; X keeps the values computed from the unmasked depth
        Z[Y <= 0] = 0
        Y[Y <= 0] = 0
    D = 1.0 / Z  # +inf where Z == 0
    conv = lambda t, k: F.conv2d(t.view(1, 1, h, w), k.view(1, 1, 3, 3), padding=1)[0, 0]  # zero padding
    if two_tap:
        Dp = F.pad(D, (1, 1, 1, 1))  # outside the image: 0
        Gu = Dp[1:-1, 2:] - Dp[1:-1, :-2]
        Gv = Dp[2:, 1:-1] - Dp[:-2, 1:-1]
    else:
        Gu = conv(D, torch.tensor([[0, 0, 0], [-1, 0, 1], [0, 0, 0]], dtype=torch.float32))
        Gv = conv(D, torch.tensor([[0, -1, 0], [0, 0, 0], [0, 1, 0]], dtype=torch.float32))
    nx_t = Gu * fx
    ny_t = Gv * fy
    phi = torch.atan(ny_t / nx_t) + f32(3.141592657)
    a, b = torch.cos(phi), torch.sin(phi)
    sx = torch.zeros(h, w)
    sy = torch.zeros(h, w)
    sz = torch.zeros(h, w)
    nan0 = lambda t: torch.where(torch.isnan(t), torch.zeros_like(t), t)
    for dv in (-1, 0, 1):  # raster order of the 8 neighbours: the summation order matters
        for du in (-1, 0, 1):
            if dv == 0 and du == 0:
                continue
            if two_tap:
                sl = (slice(1 + dv, 1 + dv + h), slice(1 + du, 1 + du + w))
                Xp, Yp, Zp = (F.pad(t, (1, 1, 1, 1)) for t in (X, Y, Z))  # outside: X = Y = Z = 0
                Xd, Yd, Zd = X - Xp[sl], Y - Yp[sl], Z - Zp[sl]
            else:  # the published diffKernelArray row: +1 at the centre, -1 at the neighbour
                k = torch.zeros(3, 3)
                k[1, 1] = 1
                k[1 + dv, 1 + du] = -1
                Xd, Yd, Zd = conv(X, k), conv(Y, k), conv(Z, k)
            nz_i = (nx_t * Xd + ny_t * Yd) / Zd
            n = torch.sqrt(nx_t * nx_t + ny_t * ny_t + nz_i * nz_i)
            sx = sx + nan0(nx_t / n)
            sy = sy + nan0(ny_t / n)
            sz = sz + nan0(nz_i / n)
    theta = -torch.atan((sx * a + sy * b) / sz)
    nx = torch.sin(theta) * torch.cos(phi)
    ny = torch.sin(theta) * torch.sin(phi)
    nz = torch.cos(theta)
    bad = torch.isnan(nz)
    nx = torch.where(bad, torch.zeros_like(nx), nx)
    ny = torch.where(bad, torch.zeros_like(ny), ny)
    nz = torch.where(bad, -torch.ones_like(nz), nz)
    sign = torch.where(ny > 0, -torch.ones_like(ny), torch.ones_like(ny))
    return torch.stack([nx * sign, ny * sign, nz * sign])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--depth", required=True, help="uint16 depth PNG")
    ap.add_argument("--scale", type=float, required=True, help="divisor: 256 (ORFD) or 1000 (KITTI road)")
    ap.add_argument("--orfd-calib")
    ap.add_argument("--fx", type=float)
    ap.add_argument("--fy", type=float)
    ap.add_argument("--cx", type=float)
    ap.add_argument("--cy", type=float)
    ap.add_argument("--no-shift-cy", action="store_true", help="do not apply cy - 8")
    ap.add_argument("--two-tap", action="store_true", help="Gu, Gv from the two non-zero taps only (not published)")
    ap.add_argument("--mask-y", action="store_true", help="SNE-RoadSeg's original Y <= 0 masking (KITTI)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    img = cv2.imread(args.depth, cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16 or img.ndim != 2:
        sys.exit(f"{args.depth}: expected a 1-channel uint16 PNG")
    if args.orfd_calib:
        fx, fy, cx, cy = read_orfd_K(args.orfd_calib)
    else:
        fx, fy, cx, cy = args.fx, args.fy, args.cx, args.cy
    cy = np.float32(cy)
    if not args.no_shift_cy:
        cy = np.float32(cy - np.float32(8))  # float32 shift, as the C++ reference does
    Z = torch.from_numpy(img.astype(np.float32) / np.float32(args.scale))
    with torch.no_grad():
        n = sne(Z, fx, fy, cx, cy, args.two_tap, args.mask_y)
    np.save(args.out, n.numpy().astype(np.float32))


if __name__ == "__main__":
    main()
