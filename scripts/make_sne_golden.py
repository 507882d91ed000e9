#!/usr/bin/python3
"""Golden SNE normals (spec section 3) in PyTorch float32 with natural IEEE semantics.

Independent of the C++ reference: inf/NaN are left to propagate as the spec's formula implies,
then NaNs are replaced exactly where the spec says. Writes a 3xHxW float32 .npy (nx, ny, nz).

  make_sne_golden.py --depth D.png --scale 256 --orfd-calib C.txt --out N.npy          (cy - 8)
  make_sne_golden.py --depth D.png --scale 1000 --fx .. --fy .. --cx .. --cy .. --no-shift-cy --out N.npy
  --conv2d: compute Gu, Gv with F.conv2d and 3x3 kernels, as the published code does (its zero
  kernel taps multiply inf, giving NaN next to every zero-depth pixel); for comparison only.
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


def sne(Z, fx, fy, cx, cy, use_conv2d=False):
    f32 = lambda x: torch.tensor(np.float32(x))
    fx, fy, cx, cy = f32(fx), f32(fy), f32(cx), f32(cy)
    h, w = Z.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    X = Z * (u - cx) / fx
    Y = Z * (v - cy) / fx  # sic: fx
    D = 1.0 / Z  # +inf where Z == 0
    if use_conv2d:
        kx = torch.tensor([[0, 0, 0], [-1, 0, 1], [0, 0, 0]], dtype=torch.float32).view(1, 1, 3, 3)
        ky = torch.tensor([[0, -1, 0], [0, 0, 0], [0, 1, 0]], dtype=torch.float32).view(1, 1, 3, 3)
        Gu = F.conv2d(D.view(1, 1, h, w), kx, padding=1)[0, 0]
        Gv = F.conv2d(D.view(1, 1, h, w), ky, padding=1)[0, 0]
    else:
        Dp = F.pad(D, (1, 1, 1, 1))  # outside the image: 0
        Gu = Dp[1:-1, 2:] - Dp[1:-1, :-2]
        Gv = Dp[2:, 1:-1] - Dp[:-2, 1:-1]
    nx_t = Gu * fx
    ny_t = Gv * fy
    phi = torch.atan(ny_t / nx_t) + f32(3.141592657)
    a, b = torch.cos(phi), torch.sin(phi)
    Xp, Yp, Zp = (F.pad(t, (1, 1, 1, 1)) for t in (X, Y, Z))  # outside: X = Y = Z = 0
    sx = torch.zeros(h, w)
    sy = torch.zeros(h, w)
    sz = torch.zeros(h, w)
    nan0 = lambda t: torch.where(torch.isnan(t), torch.zeros_like(t), t)
    for dv in (-1, 0, 1):  # raster order of the 8 neighbours: the summation order matters
        for du in (-1, 0, 1):
            if dv == 0 and du == 0:
                continue
            sl = (slice(1 + dv, 1 + dv + h), slice(1 + du, 1 + du + w))
            Xd, Yd, Zd = X - Xp[sl], Y - Yp[sl], Z - Zp[sl]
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
    ap.add_argument("--conv2d", action="store_true")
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
        n = sne(Z, fx, fy, cx, cy, args.conv2d)
    np.save(args.out, n.numpy().astype(np.float32))


if __name__ == "__main__":
    main()
