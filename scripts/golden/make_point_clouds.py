#!/usr/bin/python3
"""Writes a KITTI velodyne scan as the point cloud files ROS and PCL tools save, and its
calibration as a ROS camera_info YAML with a lidar_to_camera block: the independent writer that
tests/test_point_clouds.cpp checks offnet's readers (reference/io/point_cloud_files.cpp,
reference/io/camera_yaml.cpp) against. Only NumPy; its own LZF compressor for binary_compressed.

  make_point_clouds.py --bin velodyne/000008.bin --calib calib/000008.txt --image image_2/000008.png --out DIR

DIR/cloud_ascii.pcd, cloud_binary.pcd, cloud_compressed.pcd (fields x y z intensity, plus a
uint8 'ring' of COUNT 2 that the reader must skip), cloud_ascii.ply, cloud_binary.ply (vertex
x y z intensity, then a face element with a list property), camera.yaml (projection_matrix = P2,
lidar_to_camera = R0_rect * Tr_velo_to_cam).
"""
import argparse
import os
import struct

import numpy as np


def lzf_compress(data: bytes) -> bytes:
    """Greedy LZF: back-references to the last position of each 3-byte string within 8 KiB,
    literal runs of at most 32 bytes otherwise."""
    out = bytearray()
    literal = bytearray()
    last = {}
    i, n = 0, len(data)

    def flush():
        while literal:
            run = literal[:32]
            out.append(len(run) - 1)
            out.extend(run)
            del literal[:32]

    while i < n:
        key = data[i:i + 3]
        j = last.get(key) if len(key) == 3 else None
        if len(key) == 3:
            last[key] = i
        if j is not None and 0 < i - j <= 8192:
            length = 3
            while i + length < n and length < 264 and data[j + length] == data[i + length]:
                length += 1
            flush()
            off = i - j - 1
            code = length - 2
            if code < 7:
                out.append((code << 5) | (off >> 8))
            else:
                out.append((7 << 5) | (off >> 8))
                out.append(code - 7)
            out.append(off & 0xFF)
            for k in range(i + 1, min(i + length, n - 2)):
                last[data[k:k + 3]] = k
            i += length
        else:
            literal.append(data[i])
            i += 1
    flush()
    return bytes(out)


def read_kitti_calib(path):
    m = {}
    for line in open(path):
        if ":" in line:
            k, v = line.split(":", 1)
            try:
                m[k.strip()] = np.array([float(x) for x in v.split()])
            except ValueError:
                pass
    return m


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", head[16:24])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--calib", required=True)
    ap.add_argument("--image", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    pts = np.fromfile(a.bin, dtype="<f4").reshape(-1, 4)
    n = len(pts)
    ring = (np.arange(n) % 64).astype(np.uint8)
    header = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity ring\n"
              "SIZE 4 4 4 4 1\nTYPE F F F F U\nCOUNT 1 1 1 1 2\nWIDTH %d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
              "POINTS %d\nDATA " % (n, n))
    # %.9g: every float32 written exactly (9 significant digits round-trip).
    with open(os.path.join(a.out, "cloud_ascii.pcd"), "w") as f:
        f.write(header + "ascii\n")
        for p, r in zip(pts, ring):
            f.write("%.9g %.9g %.9g %.9g %d %d\n" % (p[0], p[1], p[2], p[3], r, r))
    rec = np.zeros(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("i", "<f4"), ("r", "u1", (2,))])
    rec["x"], rec["y"], rec["z"], rec["i"] = pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3]
    rec["r"] = ring[:, None]
    with open(os.path.join(a.out, "cloud_binary.pcd"), "wb") as f:
        f.write((header + "binary\n").encode())
        f.write(rec.tobytes())
    # binary_compressed: each field's values one after another, then LZF.
    soa = b"".join([pts[:, k].astype("<f4").tobytes() for k in range(4)] + [np.repeat(ring[:, None], 2, 1).tobytes()])
    comp = lzf_compress(soa)
    with open(os.path.join(a.out, "cloud_compressed.pcd"), "wb") as f:
        f.write((header + "binary_compressed\n").encode())
        f.write(struct.pack("<II", len(comp), len(soa)))
        f.write(comp)
    ply_head = ("ply\nformat %s 1.0\ncomment written by scripts/golden/make_point_clouds.py\nelement vertex %d\n"
                "property float x\nproperty float y\nproperty float z\nproperty float intensity\n"
                "element face 1\nproperty list uchar int vertex_indices\nend_header\n")
    with open(os.path.join(a.out, "cloud_ascii.ply"), "w") as f:
        f.write(ply_head % ("ascii", n))
        for p in pts:
            f.write("%.9g %.9g %.9g %.9g\n" % tuple(p))
        f.write("3 0 1 2\n")
    with open(os.path.join(a.out, "cloud_binary.ply"), "wb") as f:
        f.write((ply_head % ("binary_little_endian", n)).encode())
        f.write(pts.astype("<f4").tobytes())
        f.write(struct.pack("<Biii", 3, 0, 1, 2))
    c = read_kitti_calib(a.calib)
    r0 = np.eye(4)
    r0[:3, :3] = c["R0_rect"].reshape(3, 3)
    tr = np.eye(4)
    tr[:3, :] = c["Tr_velo_to_cam"].reshape(3, 4)
    lidar_to_camera = r0 @ tr
    w, h = png_size(a.image)
    p2 = c["P2"]
    k = p2.reshape(3, 4)[:, :3]

    def block(rows, cols, values):
        return "  rows: %d\n  cols: %d\n  data: [%s]\n" % (rows, cols, ", ".join("%.17g" % v for v in values))

    with open(os.path.join(a.out, "camera.yaml"), "w") as f:
        f.write("# KITTI P2 camera as a ROS camera_info file, plus the velodyne -> camera transform\n")
        f.write("image_width: %d\nimage_height: %d\ncamera_name: kitti_p2\n" % (w, h))
        f.write("camera_matrix:\n" + block(3, 3, k.ravel()))
        f.write("distortion_model: plumb_bob\ndistortion_coefficients:\n" + block(1, 5, [0] * 5))
        f.write("rectification_matrix:\n" + block(3, 3, np.eye(3).ravel()))
        f.write("projection_matrix:\n" + block(3, 4, p2))
        f.write("lidar_to_camera:\n" + block(4, 4, lidar_to_camera.ravel()))
    print("make_point_clouds: %d points -> %s" % (n, a.out))


if __name__ == "__main__":
    main()
