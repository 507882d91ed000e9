"""offnet.Freespace against `offnet infer`, bit for bit: the pixels of <ts>_mask.png and, with
--logits, the logits .npy; on the CPU reference and on the default Vulkan device; dense depth
(the bundled ORFD frames) and LiDAR (the bundled KITTI object frames); a normals model (OFF-Net)
and a depth model (FuseNet), with seeded random checkpoints at a small network size."""

import os

import numpy as np
import pytest

import offnet
from conftest import ORFD_SEQUENCE, read_png_gray8

KITTI = os.path.join(offnet.data_dir(), "kitti-object", "training")


def device_flags(device):
    return ["--device", "cpu"] if device == "cpu" else []  # None: the default device, as the CLI


def resize_linear(src, height, width):
    """cv::resize INTER_LINEAR of a float32 plane, written out in numpy (the reference for prob):
    half-pixel centres, the neighbour index and weight clamped at the edges."""
    def taps(dst, n):
        f = (np.arange(dst, dtype=np.float64) + 0.5) * (n / dst) - 0.5
        i0 = np.floor(f).astype(int)
        w = f - i0
        w[i0 < 0], i0[i0 < 0] = 0, 0
        w[i0 >= n - 1], i0[i0 >= n - 1] = 0, n - 1
        return i0, np.minimum(i0 + 1, n - 1), w
    y0, y1, wy = taps(height, src.shape[0])
    x0, x1, wx = taps(width, src.shape[1])
    s = src.astype(np.float64)
    rows = s[y0] * (1 - wy)[:, None] + s[y1] * wy[:, None]
    return rows[:, x0] * (1 - wx) + rows[:, x1] * wx


def check_outputs(out_dir, name, result, logits_too=False):
    mask, prob = result[:2]
    want = read_png_gray8(os.path.join(out_dir, name + "_mask.png"))
    # read_image takes the tool's own 1-channel pictures (the PNG read by hand in conftest).
    assert np.array_equal(offnet.read_image(os.path.join(out_dir, name + "_mask.png")), want)
    assert offnet.read_image(os.path.join(out_dir, name + "_overlay.png")).shape[2] == 3
    assert mask.dtype == np.uint8 and mask.shape == want.shape
    assert np.array_equal(mask, want), f"{name}: {np.count_nonzero(mask != want)} mask pixels differ"
    assert prob.dtype == np.float32 and prob.flags.c_contiguous and prob.shape == mask.shape  # at the mask's size
    assert prob.min() >= 0 and prob.max() <= 1
    if logits_too:
        logits = result[2]
        path = os.path.join(out_dir, name + "_logits.npy")
        assert logits.shape == np.load(path).shape
        assert open(path, "rb").read().endswith(logits.tobytes()), f"{name}: logits differ"


@pytest.fixture(scope="module")
def checkpoints(scratch):
    """Seeded random checkpoints (as tests/test_cli_models.cpp makes them), saved for the CLI."""
    made = {}
    for arch in ("offnet-b1", "fusenet"):
        model = offnet.random_model(arch, seed=7)
        path = os.path.join(scratch, arch + ".safetensors")
        model.save(path)
        made[arch] = (model, path)
    return made


@pytest.mark.parametrize("device", ["cpu", None])
def test_geometric_matches_infer(cli, scratch, orfd_arrays, device):
    out = os.path.join(scratch, f"geometric-{device}")
    cli("infer", "--model", "geometric", "--data", ORFD_SEQUENCE, "--out", out, *device_flags(device))
    fs = offnet.Freespace(device=device)
    assert fs.model is None and fs.size == (1280, 704) and fs.format == "orfd"
    results = fs.run_many([(image, depth, calib) for _, image, depth, calib in orfd_arrays])
    for (name, *_), result in zip(orfd_arrays, results):
        check_outputs(os.path.join(out, "y0613_1242"), name, result)
        # write_mask writes what infer wrote, byte for byte.
        mine = os.path.join(scratch, f"geometric-{device}-{name}_mask.png")
        offnet.write_mask(mine, result[0])
        with open(mine, "rb") as a, open(os.path.join(out, "y0613_1242", name + "_mask.png"), "rb") as b:
            assert a.read() == b.read()
        # write_overlay: infer's three-panel picture from the image, the mask and the frame's normals.
        image, depth, calib = next(a[1:] for a in orfd_arrays if a[0] == name)
        overlay = os.path.join(scratch, f"geometric-{device}-{name}_overlay.png")
        offnet.write_overlay(overlay, image, result[0], offnet.normals(depth, calib, device=device))
        with open(overlay, "rb") as a, open(os.path.join(out, "y0613_1242", name + "_overlay.png"), "rb") as b:
            assert a.read() == b.read()


@pytest.mark.parametrize("device", ["cpu", None])
def test_network_matches_infer(cli, scratch, orfd_arrays, checkpoints, device):
    model, path = checkpoints["offnet-b1"]
    out = os.path.join(scratch, f"b1-{device}")
    cli("infer", "--weights", path, "--data", ORFD_SEQUENCE, "--size", "64x64", "--logits", "--out", out,
        *device_flags(device))
    # The Model object and its file give the same runner.
    fs = offnet.Freespace(model if device else path, device=device, size=(64, 64))
    assert fs.model.architecture == "offnet-b1"
    results = fs.run_many([(image, depth, calib) for _, image, depth, calib in orfd_arrays], logits=True)
    for (name, *_), result in zip(orfd_arrays, results):
        check_outputs(os.path.join(out, "y0613_1242"), name, result, logits_too=True)
        mask, prob, logits = result
        assert prob.shape == (720, 1280) and logits.shape == (1, 2, 16, 16)
        # prob: the softmax at the network's 16 x 16 output, resized bilinearly to the image. 1e-6:
        # float32 softmax (a few ulp of values <= 1) and OpenCV's float32 weights against float64.
        e = np.exp(logits[0] - logits[0].max(axis=0))
        np.testing.assert_allclose(prob, resize_linear(e[1] / e.sum(axis=0), 720, 1280), atol=1e-6)


def test_depth_model_matches_infer(cli, scratch, orfd_arrays, checkpoints):
    """FuseNet takes depth: the dense depth here (the frames have no sparse depth), as float32
    metres or as the PNG's uint16 values."""
    model, path = checkpoints["fusenet"]
    name, image, depth, calib = orfd_arrays[0]
    _, image_path, depth_path, calib_path = [os.path.join(ORFD_SEQUENCE, d, name + e) for d, e in
                                             (("", ""), ("image_data", ".png"), ("dense_depth", ".png"),
                                              ("calib", ".txt"))]
    out = os.path.join(scratch, "fusenet")
    cli("infer", "--weights", path, "--image", image_path, "--depth", depth_path, "--calib", calib_path,
        "--depth-input", "dense", "--size", "64x64", "--logits", "--out", out)
    with pytest.raises(offnet.InvalidArgument, match="takes sparse depth"):
        offnet.Freespace(model, device="default", size=(64, 64)).run(image, depth, calib)
    fs = offnet.Freespace(model, device="default", size=(64, 64), depth_input="dense")
    result = fs.run(image, depth, calib_path, logits=True)
    check_outputs(out, name, result, logits_too=True)
    png_values = (depth * 256).astype(np.uint16)  # exact: depth = value / 256
    again = fs.run(image, png_values, calib, logits=True)
    assert all(np.array_equal(a, b) for a, b in zip(result, again))


@pytest.mark.parametrize("device", ["cpu", None])
def test_lidar_matches_infer(cli, scratch, device):
    """KITTI: LiDAR points -> sparse -> dense depth -> normals -> geometric baseline."""
    frames = ["000000", "000001"] if device == "cpu" else ["000000"]
    out = os.path.join(scratch, f"kitti-{device}")
    fs = offnet.Freespace(device=device, size=(1248, 384), format="kitti")
    for n in frames:
        image, scan, calib = (os.path.join(KITTI, "image_2", n + ".png"), os.path.join(KITTI, "velodyne", n + ".bin"),
                              os.path.join(KITTI, "calib", n + ".txt"))
        cli("infer", "--model", "geometric", "--format", "kitti", "--size", "1248x384", "--image", image, "--lidar",
            scan, "--calib", calib, "--out", out, *device_flags(device))
        raw = np.fromfile(scan, np.float32).reshape(-1, 4)  # x, y, z, reflectance
        result = fs.run(offnet.read_image(image), raw, offnet.read_calib(calib, format="kitti"))
        check_outputs(out, n, result)
        xyz = fs.run(offnet.read_image(image), offnet.read_lidar(scan, "kitti"), calib)
        assert all(np.array_equal(a, b) for a, b in zip(result, xyz))


def test_run_many_crosses_its_chunks(orfd_arrays):
    """run_many takes the frames' arrays eight at a time: twelve frames cross a chunk, each result is
    run()'s, and an argument error past the first chunk names its frame."""
    fs = offnet.Freespace(size=(320, 192))
    frames = [a[1:] for a in orfd_arrays] * 2
    assert len(frames) > 8
    results = fs.run_many(frames)
    assert len(results) == len(frames)
    for (image, depth, calib), got in zip(frames, results):
        want = fs.run(image, depth, calib)
        assert all(np.array_equal(a, b) for a, b in zip(got, want))
    image, depth, calib = frames[0]
    with pytest.raises(offnet.InvalidArgument, match=r"frames\[9\]: depth is 1280x10"):
        fs.run_many(frames[:9] + [(image, depth[:10].copy(), calib)])
