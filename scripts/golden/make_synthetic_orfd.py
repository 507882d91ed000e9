#!/usr/bin/python3
"""Synthetic dataset in the ORFD layout, for tests and for running the pipeline without ORFD.

  ROOT/<split>/<sequence>/{image_data,dense_depth,sparse_depth,lidar_data,calib,gt_image}/

Scene: a camera 1.6 m above a flat ground plane, pitched down, and a box obstacle ahead.
Depth is ray-cast per pixel (camera z, metres), stored as uint16 PNG of round(depth * 256);
0 where the ray hits nothing within --max-depth (sky). Ground truth gt_image/<ts>_fillcolor.png:
white = ground reachable, grey (128) = ground not reachable (beyond --reach m, or behind a
full-width --wall), black = obstacle or sky. calib/<ts>.txt in ORFD's format (cam_K, cam_RT car ->
camera, lidar_R, lidar_T; car frame x right, y forward, z up; LiDAR frame = car frame).
lidar_data/<ts>.bin: float32 x 5 per point (x, y, z, intensity, ring) sampled from the depth on
every 8th row; sparse_depth/ holds the same samples.

  make_synthetic_orfd.py --out DIR [--width 1280 --height 720] [--splits training,testing]
      [--sequences 1] [--frames 3] [--seed 0] [--wall]
      [--missing gt_image,calib]   remove those files of the first frame of each split
      [--corrupt dense_depth]      overwrite that file of the second frame with garbage bytes
      [--empty-split validation]   also create that split folder with nothing in it

ORFD's real frames are 1280x720 and the network runs at 1280x704 (multiples of 32); the
intrinsics scale with --width/--height so smaller scenes look the same.
"""
import argparse
import os
import sys

import cv2
import numpy as np

PART_FILES = {
    "image_data": "{ts}.png", "dense_depth": "{ts}.png", "sparse_depth": "{ts}.png",
    "lidar_data": "{ts}.bin", "calib": "{ts}.txt", "gt_image": "{ts}_fillcolor.png",
}


def camera(width, height, pitch_deg, cam_h):
    fx = fy = 1480.0 * width / 1280.0
    cx, cy = width / 2.0 - 0.5, height / 2.0 + 10.0 * height / 720.0
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    # car -> camera: cam_x = car_x, cam_y = -car_z, cam_z = car_y, then pitched down about cam_x.
    R0 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    p = np.deg2rad(pitch_deg)
    Rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    R = Rx @ R0
    c = np.array([0.0, 0.0, cam_h])          # camera centre in the car frame
    T = -R @ c
    return K, R, T, c


def ray_cast(width, height, K, R, c, box, max_depth):
    """Camera-frame depth per pixel and what was hit (0 none, 1 ground, 2 box) + hit points."""
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    d_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    d = d_cam @ R            # rows: R^T d_cam, the ray in the car frame (camera z = t)
    t_ground = np.where(d[..., 2] < -1e-9, -c[2] / np.where(d[..., 2] < -1e-9, d[..., 2], -1), np.inf)
    lo, hi = np.array(box[0]), np.array(box[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - c) / d
        t2 = (hi - c) / d
    tmin = np.nanmax(np.minimum(t1, t2), -1)
    tmax = np.nanmin(np.maximum(t1, t2), -1)
    t_box = np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)
    t = np.minimum(t_ground, t_box)
    hit = np.where(np.isinf(t), 0, np.where(t_box < t_ground, 2, 1))
    t = np.where(t <= max_depth, t, 0.0)
    hit = np.where(t > 0, hit, 0)
    points = c + d * t[..., None]
    return t.astype(np.float32), hit, points


def make_frame(args, rng, frame_index):
    K, R, T, c = camera(args.width, args.height, args.pitch, args.cam_h)
    bx = rng.uniform(-1.5, 1.5)
    by = rng.uniform(7.0, 10.0)
    if args.wall:
        box = ((-1000.0, by, 0.0), (1000.0, by + 1.0, 1.0))
    else:
        box = ((bx - 1.0, by, 0.0), (bx + 1.0, by + 2.0, 1.2))
    depth, hit, pts = ray_cast(args.width, args.height, K, R, c, box, args.max_depth)
    ground = hit == 1
    behind_wall = ground & (pts[..., 1] > by) if args.wall else np.zeros_like(ground)
    reachable = ground & (pts[..., 1] <= args.reach) & ~behind_wall
    gt = np.zeros((args.height, args.width, 3), np.uint8)
    gt[ground] = 128
    gt[reachable] = 255
    # RGB (stored BGR by cv2): textured ground, a reddish box, a pale sky.
    noise = rng.integers(-12, 13, size=(args.height, args.width, 1))
    rgb = np.zeros((args.height, args.width, 3), np.int32)
    rgb[:] = (200, 215, 230)
    rgb[ground] = (150, 120, 90)
    rgb[hit == 2] = (170, 60, 50)
    rgb = np.clip(rgb + noise * (hit > 0)[..., None], 0, 255).astype(np.uint8)
    depth_png = np.clip(np.round(depth.astype(np.float64) * 256), 0, 65535).astype(np.uint16)
    # LiDAR-like samples: every 8th row, every 2nd column, where there is depth.
    sparse = np.zeros_like(depth_png)
    sparse[::8, ::2] = depth_png[::8, ::2]
    sel = np.zeros(depth.shape, bool)
    sel[::8, ::2] = depth[::8, ::2] > 0
    lidar = np.zeros((int(sel.sum()), 5), np.float32)
    lidar[:, :3] = pts[sel]
    lidar[:, 4] = (np.nonzero(sel)[0] // 8) % 40
    RT = np.eye(4)
    RT[:3, :3] = R
    RT[:3, 3] = T
    fmt = lambda a: " ".join(repr(float(x)) for x in np.asarray(a).ravel())
    calib = (f"cam_K: {fmt(K)} \ncam_RT: {fmt(RT)} \nlidar_R: {fmt(np.eye(3))} \n"
             f"lidar_T: {fmt(np.zeros(3))} ")
    return {"image_data": rgb[..., ::-1], "dense_depth": depth_png, "sparse_depth": sparse,
            "lidar_data": lidar, "calib": calib, "gt_image": gt[..., ::-1]}


def write_part(path, part, value):
    if part == "lidar_data":
        value.astype("<f4").tofile(path)
    elif part == "calib":
        with open(path, "w") as f:
            f.write(value)
    elif not cv2.imwrite(path, np.ascontiguousarray(value)):
        sys.exit(f"cannot write {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--splits", default="training,testing")
    ap.add_argument("--sequences", type=int, default=1)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pitch", type=float, default=5.0, help="camera pitch down, degrees")
    ap.add_argument("--cam-h", type=float, default=1.6, help="camera height above ground, m")
    ap.add_argument("--max-depth", type=float, default=60.0)
    ap.add_argument("--reach", type=float, default=30.0, help="ground beyond this is grey (m)")
    ap.add_argument("--wall", action="store_true", help="the obstacle spans the whole width")
    ap.add_argument("--missing", default="", help="parts removed from each split's first frame")
    ap.add_argument("--corrupt", default="", help="parts garbled in each split's second frame")
    ap.add_argument("--empty-split", default="")
    args = ap.parse_args()
    for opt in ("missing", "corrupt"):
        for part in filter(None, getattr(args, opt).split(",")):
            if part not in PART_FILES:
                sys.exit(f"--{opt}: unknown part '{part}' (expected one of {', '.join(PART_FILES)})")
    if args.width < 8 or args.height < 8:
        sys.exit("--width and --height must be >= 8")
    rng = np.random.default_rng(args.seed)
    ts0 = 1623721491895
    for split in filter(None, args.splits.split(",")):
        for s in range(args.sequences):
            seq = os.path.join(args.out, split, f"synth_{s:02d}")
            for part in PART_FILES:
                os.makedirs(os.path.join(seq, part), exist_ok=True)
            for f in range(args.frames):
                ts = str(ts0 + 100 * f + 10000 * s)
                parts = make_frame(args, rng, f)
                for part, name in PART_FILES.items():
                    path = os.path.join(seq, part, name.format(ts=ts))
                    if s == 0 and f == 0 and part in args.missing.split(","):
                        continue
                    write_part(path, part, parts[part])
                    if s == 0 and f == 1 and part in args.corrupt.split(","):
                        with open(path, "wb") as fh:
                            fh.write(b"not an image\0\1\2")
    if args.empty_split:
        os.makedirs(os.path.join(args.out, args.empty_split), exist_ok=True)


if __name__ == "__main__":
    main()
