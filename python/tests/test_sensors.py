"""The sensor pipeline from Python against `offnet depth` and `offnet normals`, bit for bit, on the
CPU reference and the default Vulkan device: LiDAR projection and depth completion (KITTI object
frame), SNE normals (ORFD frame; KITTI road with both published SNE variants)."""

import os

import numpy as np
import pytest

import offnet
from conftest import orfd_frames

KITTI = os.path.join(offnet.data_dir(), "kitti-object", "training")
ROAD = os.path.join(offnet.data_dir(), "kitti-road-sne")


def device_flags(device):
    return ["--device", "cpu"] if device == "cpu" else []


def as_depth_png(depth):
    """What write_depth_png stores (round(depth * 256), clamped) and read_depth reads back."""
    return (np.clip(np.rint(depth.astype(np.float64) * 256), 0, 65535) / 256).astype(np.float32)


@pytest.mark.parametrize("device", ["cpu", None])
def test_depth_matches_cli(cli, scratch, device):
    image, scan, calib_path = (os.path.join(KITTI, "image_2", "000001.png"),
                               os.path.join(KITTI, "velodyne", "000001.bin"),
                               os.path.join(KITTI, "calib", "000001.txt"))
    sparse_png, dense_png = (os.path.join(scratch, f"{k}-{device}.png") for k in ("sparse", "dense"))
    cli("depth", "--format", "kitti", "--image", image, "--lidar", scan, "--calib", calib_path, "--sparse",
        sparse_png, "--dense", dense_png, "--quiet", *device_flags(device))
    h, w = offnet.read_image(image).shape[:2]
    points = offnet.read_lidar(scan, "kitti")
    assert points.dtype == np.float32 and points.shape[1] == 3
    calib = offnet.read_calib(calib_path, "kitti")
    sparse = offnet.project_lidar(points, calib, w, h, device=device)
    dense = offnet.complete_depth(points, calib, w, h, device=device)
    assert sparse.shape == dense.shape == (h, w) and sparse.dtype == dense.dtype == np.float32
    assert np.count_nonzero(sparse) > 1000 and np.count_nonzero(dense) > np.count_nonzero(sparse)
    assert np.array_equal(as_depth_png(sparse), offnet.read_depth(sparse_png, 256))
    assert np.array_equal(as_depth_png(dense), offnet.read_depth(dense_png, 256))


@pytest.mark.parametrize("device", ["cpu", None])
def test_normals_match_cli(cli, scratch, device):
    _, _, depth_path, calib_path = orfd_frames()[0]
    out = os.path.join(scratch, f"normals-{device}.npy")
    cli("normals", "--depth", depth_path, "--calib", calib_path, "--out", out, "--quiet", *device_flags(device))
    n = offnet.normals(offnet.read_depth(depth_path), calib_path, device=device)
    assert n.shape == (3, 720, 1280) and n.dtype == np.float32
    assert np.load(out).tobytes() == n.tobytes()


@pytest.mark.parametrize("sne", ["orfd", "roadseg"])
def test_kitti_road_normals_match_cli(cli, scratch, sne):
    depth_path, calib_path = os.path.join(ROAD, "depth_u16.png"), os.path.join(ROAD, "calib.txt")
    out = os.path.join(scratch, f"road-{sne}.npy")
    cli("normals", "--format", "kitti", "--sne", sne, "--depth", depth_path, "--calib", calib_path, "--out", out,
        "--quiet", "--device", "cpu")
    depth = offnet.read_depth(depth_path, 1000)
    n = offnet.normals(depth, calib_path, format="kitti", sne=sne, device="cpu")
    assert np.load(out).tobytes() == n.tobytes()
    png_values = np.rint(depth * 1000).astype(np.uint16)  # the PNG's values: the same normals
    assert np.array_equal(offnet.normals(png_values, offnet.read_calib(calib_path, "kitti"), sne=sne, device="cpu"), n)


def test_calib():
    _, _, _, path = orfd_frames()[0]
    c = offnet.read_calib(path)
    assert c.format == "orfd" and c.path == path
    m = c.matrices
    assert m["K"].shape == (3, 3) and m["RT"].shape == (4, 4) and m["lidar_T"].shape == (3,)
    assert c.intrinsics["fx"] == np.float32(m["K"][0, 0]) and c.intrinsics["cy"] == np.float32(m["K"][1, 2])
    k = offnet.read_calib(os.path.join(ROAD, "calib.txt"), format="kitti")
    assert k.format == "kitti" and k.matrices["P2"].shape == (3, 4)
