"""Bad arguments raise before any work, naming the argument: wrong dtype, wrong shape, a
non-contiguous array, NaN where the tool rejects it; the library's errors keep the tool's
messages and map onto offnet.Error's subclasses."""

import os

import numpy as np
import pytest

import offnet
from conftest import orfd_frames


@pytest.fixture(scope="module")
def frame(orfd_arrays):
    return orfd_arrays[0][1:]


@pytest.fixture(scope="module")
def fs():
    return offnet.Freespace()


def test_hierarchy():
    assert issubclass(offnet.Error, RuntimeError)
    assert issubclass(offnet.InvalidArgument, offnet.Error) and issubclass(offnet.InvalidArgument, ValueError)
    assert issubclass(offnet.DeviceNotFound, offnet.InvalidArgument)
    for e in (offnet.OutOfDeviceMemory, offnet.DeviceLost, offnet.WriteError):
        assert issubclass(e, offnet.Error) and not issubclass(e, ValueError)


def test_image_arguments(fs, frame):
    image, depth, calib = frame
    cases = [
        (image.astype(np.float32), "image: expected dtype uint8, got float32"),
        (image[:, :, 0].copy(), "image: expected 3 dimensions"),
        (np.zeros((720, 1280, 4), np.uint8), "image: expected H x W x 3"),
        (image[:, ::2], "image: the array is not C-contiguous"),
        ([[1, 2, 3]], "image: expected a numpy array, got list"),
    ]
    for bad, message in cases:
        with pytest.raises(ValueError, match=message):
            fs.run(bad, depth, calib)


def test_depth_and_points_arguments(fs, frame):
    image, depth, calib = frame
    nan = depth.copy()
    nan[100, 200] = np.nan
    with pytest.raises(offnet.InvalidArgument, match=r"depth has NaN .*100, 200"):
        fs.run(image, nan, calib)
    with pytest.raises(offnet.InvalidArgument, match="depth must be >= 0"):
        fs.run(image, -depth, calib)
    with pytest.raises(offnet.InvalidArgument, match="depth: expected dtype float32, got float64"):
        fs.run(image, depth.astype(np.float64), calib)
    with pytest.raises(offnet.InvalidArgument, match="depth is 1280x360 but the image is 1280x720"):
        fs.run(image, depth[:360].copy(), calib)
    with pytest.raises(offnet.InvalidArgument, match="not C-contiguous"):
        fs.run(image, np.asfortranarray(depth), calib)
    with pytest.raises(offnet.InvalidArgument, match="points: expected N x C LiDAR points"):
        fs.run(image, np.zeros((10, 2), np.float32), calib)
    with pytest.raises(offnet.InvalidArgument, match="points: all 10 points have NaN/inf"):
        fs.run(image, np.full((10, 4), np.nan, np.float32), calib)
    # sparse= where nothing would read it: refused, not ignored.
    with pytest.raises(offnet.InvalidArgument, match="sparse: the geometric baseline takes no sparse depth"):
        fs.run(image, depth, calib, sparse=depth)
    with pytest.raises(offnet.InvalidArgument, match="depth_input does not apply to model='geometric'"):
        offnet.Freespace(model="geometric", depth_input="sparse", device="cpu")
    with pytest.raises(offnet.InvalidArgument, match="frames\\[1\\]: depth has NaN"):
        fs.run_many([(image, depth, calib), (image, nan, calib)])
    with pytest.raises(offnet.InvalidArgument, match="a KITTI calibration, but format='orfd'"):
        fs.run(image, depth, offnet.read_calib(os.path.join(offnet.data_dir(), "kitti-road-sne", "calib.txt"),
                                               "kitti"))
    with pytest.raises(offnet.InvalidArgument, match="depth has NaN"):
        offnet.normals(nan, calib)


def test_network_arguments():
    model = offnet.random_model("offnet-b1")
    rgb = np.zeros((1, 3, 64, 64), np.float32)
    with pytest.raises(offnet.InvalidArgument, match="rgb: expected dtype float32, got float64"):
        model.forward(rgb.astype(np.float64), rgb)
    # A big-endian float32 has the same dtype name: the message says what differs.
    with pytest.raises(offnet.InvalidArgument, match=r"rgb: expected native \(little-endian\) float32, got big-endian"):
        model.forward(rgb.astype(">f4"), rgb)
    with pytest.raises(offnet.InvalidArgument, match="normals: expected 1x3xHxW or 3xHxW"):
        model.forward(rgb, rgb[:, :1].copy())
    with pytest.raises(offnet.InvalidArgument, match="not a multiple of 32"):
        model.forward(rgb[..., :48].copy(), rgb[..., :48].copy())
    nan = rgb.copy()
    nan[0, 1, 2, 3] = np.nan
    with pytest.raises(offnet.InvalidArgument, match=r"input 'rgb' has NaN .*\[0, 1, 2, 3\]"):
        model.forward(nan, rgb)
    with pytest.raises(offnet.InvalidArgument, match="not C-contiguous"):
        model.forward(rgb.transpose(0, 1, 3, 2), rgb)
    with pytest.raises(offnet.InvalidArgument, match="fp16_storage needs a Vulkan device"):
        model.forward(rgb, rgb, device="cpu", fp16_storage=True)
    # FuseNet takes multiples of 16, from 32 up: the rule, not an op deep inside, says so.
    small = np.zeros((1, 3, 16, 16), np.float32)
    with pytest.raises(offnet.InvalidArgument, match="FuseNet needs at least 32x32"):
        offnet.random_model("fusenet").forward(small, small[:, :1].copy())
    with pytest.raises(offnet.InvalidArgument, match="architecture 'offnet-b9'"):
        offnet.random_model("offnet-b9")


def test_freespace_takes_the_bounds_the_cli_takes():
    # The CLI caps --ransac-iterations and --size; Python's arguments go through the same bounds
    # (2**31-1 iterations ran for hours; a 16384x16384 size allocated gigabytes).
    with pytest.raises(offnet.InvalidArgument, match=r"ransac_iterations: expected 1\.\.1000000, got 2147483647"):
        offnet.Freespace(model="geometric", device="cpu", ransac_iterations=2**31 - 1)
    with pytest.raises(offnet.InvalidArgument, match="at most 8192x8192 pixels"):
        offnet.Freespace(model="geometric", device="cpu", size=(16384, 16384))


def test_library_errors(scratch):
    with pytest.raises(offnet.Error, match="no such file") as e:
        offnet.read_image(os.path.join(scratch, "missing.png"))
    assert not isinstance(e.value, ValueError)  # a bad file, not a bad argument
    bad = os.path.join(scratch, "short.bin")
    open(bad, "wb").write(b"\0" * 10)
    with pytest.raises(offnet.Error, match="not a multiple of 20"):
        offnet.read_lidar(bad)
    with pytest.raises(offnet.DeviceNotFound):
        offnet.Freespace(device="no such device")
    with pytest.raises(offnet.InvalidArgument, match="size 100x64"):
        offnet.Freespace(size=(100, 64))
    with pytest.raises(offnet.InvalidArgument, match="a network needs weights"):
        offnet.Freespace(model="network")
    with pytest.raises(offnet.InvalidArgument, match="format must be 'orfd' or 'kitti'"):
        offnet.read_calib(orfd_frames()[0][3], format="nuscenes")
    with pytest.raises(offnet.InvalidArgument, match="device: expected None"):
        offnet.Freespace(device=True)


def test_picture_writers_check_their_arrays(scratch):
    image = np.zeros((8, 8, 3), np.uint8)
    mask = np.zeros((8, 8), np.uint8)
    normals = np.zeros((3, 8, 8), np.float32)
    out = os.path.join(scratch, "overlay.png")
    if os.path.exists(out):
        os.remove(out)  # a previous run's (the scratch folder persists)
    with pytest.raises(offnet.InvalidArgument, match="image: expected H x W x 3 uint8 RGB"):
        offnet.write_overlay(out, np.zeros((8, 8, 4), np.uint8), mask, normals)
    with pytest.raises(offnet.InvalidArgument, match="mask: expected dtype uint8"):
        offnet.write_overlay(out, image, mask.astype(np.float32), normals)
    with pytest.raises(offnet.InvalidArgument, match="normals: expected 3 x H x W float32"):
        offnet.write_overlay(out, image, mask, normals[:1].copy())
    nan = normals.copy()
    nan[2, 1, 1] = np.nan
    with pytest.raises(offnet.InvalidArgument, match="normals.*NaN"):
        offnet.write_overlay(out, image, mask, nan)
    with pytest.raises(offnet.InvalidArgument, match="mask: the picture is empty"):
        offnet.write_mask(out, np.zeros((0, 8), np.uint8))
    assert not os.path.exists(out)
    offnet.write_overlay(out, image, mask, normals)
    assert offnet.read_image(out).shape == (4, 12, 3)  # three half-size panels


def test_arguments_of_the_wrong_kind_name_the_argument(orfd_arrays):
    """No bare "Unable to cast Python instance to C++ type": each argument says what it takes."""
    _, image, depth, calib = orfd_arrays[0]
    points = np.zeros((100, 4), np.float32)
    points[:, 0] = 5
    with pytest.raises(offnet.InvalidArgument, match=r"width: expected an int \(pixels\), got float"):
        offnet.project_lidar(points, calib, 64.5, 32, device="cpu")
    with pytest.raises(offnet.InvalidArgument, match="format: expected 'orfd' or 'kitti', got int"):
        offnet.project_lidar(points, calib, format=3, device="cpu")
    with pytest.raises(offnet.InvalidArgument, match="depth_scale: expected a number, got str"):
        offnet.normals(depth, calib, depth_scale="256", device="cpu")
    with pytest.raises(offnet.InvalidArgument, match="shift_cy: expected True, False or None, got int"):
        offnet.normals(depth, calib, shift_cy=5, device="cpu")
    with pytest.raises(offnet.InvalidArgument, match="model: expected 'network' or 'geometric', got int"):
        offnet.Freespace(model=1, device="cpu")
    # The CLI's --size bound on every size: 10^5 x 10^5 would allocate 40 GB.
    with pytest.raises(offnet.InvalidArgument, match=r"width x height 100000x100000: at most 8192x8192 pixels"):
        offnet.project_lidar(points, calib, 100000, 100000, device="cpu")
    with pytest.raises(offnet.InvalidArgument, match=r"width: 2147483648 is out of range \(expected an int"):
        offnet.project_lidar(points, calib, 2**31, 32, device="cpu")
    # Typed arguments are converted by the binding, not pybind11: a wrong type or an int out of
    # range names the argument (pybind11's own error is "incompatible function arguments").
    typed = [
        (lambda: offnet.Freespace(size=(2**31, 64)), r"size width: 2147483648 is out of range \(expected an int\)"),
        (lambda: offnet.Freespace(size=64), r"size: expected \(width, height\), two ints, got int"),
        (lambda: offnet.Freespace(size=(64, 64, 3)), r"size: expected \(width, height\), two ints, got tuple"),
        (lambda: offnet.Freespace(format=3), "format: expected 'orfd' or 'kitti', got int"),
        (lambda: offnet.Freespace(depth_input=None), "depth_input: expected 'auto', 'sparse' or 'dense', got NoneType"),
        (lambda: offnet.Freespace(fp16_storage=1), "fp16_storage: expected True or False, got int"),
        (lambda: offnet.Freespace(max_angle="20"), "max_angle: expected a number, got str"),
        (lambda: offnet.Freespace(ransac_iterations=2.5), "ransac_iterations: expected an int, got float"),
        (lambda: offnet.read_calib(3), r"path: expected a path \(str or os.PathLike\), got int"),
        (lambda: offnet.read_calib("calib.txt", format=1), "format: expected 'orfd' or 'kitti', got int"),
        (lambda: offnet.read_lidar(1.5), r"path: expected a path \(str or os.PathLike\), got float"),
        (lambda: offnet.read_depth("d.png", scale="256"), "scale: expected a number, got str"),
        (lambda: offnet.normals(depth, calib, sne=2, device="cpu"), "sne: expected 'orfd', 'roadseg' or 'two-tap', got int"),
    ]
    for call, message in typed:
        with pytest.raises(offnet.InvalidArgument, match=message):
            call()


def test_a_depth_map_of_another_size_is_not_taken_for_points(fs, orfd_arrays):
    _, image, depth, calib = orfd_arrays[0]
    for wrong in (depth[:48, :64].copy(), depth[:, :40].copy(), depth[:100, :8].T.copy().astype(np.uint16)):
        with pytest.raises(offnet.InvalidArgument, match=r"depth is \d+x\d+ but the image is 1280x720 \(LiDAR points would be N x C float32, C in \[3, 16\]\)"):
            fs.run(image, wrong, calib)
    with pytest.raises(offnet.InvalidArgument, match=r"points: expected N x C LiDAR points with C in \[3, 16\]"):
        offnet.project_lidar(np.zeros((10, 17), np.float32), calib, device="cpu")


def test_points_and_depth_keywords_say_what_the_array_is(fs, orfd_arrays):
    """A float32 depth map of another size with 3..16 columns has a point list's shape, so the
    positional points_or_depth takes it for points; depth= and points= say which it is."""
    _, image, depth, calib = orfd_arrays[0]
    narrow = depth[:, :8].copy()  # 720 x 8 float32: a point list's shape
    with pytest.raises(offnet.InvalidArgument, match=r"^depth is 8x720 but the image is 1280x720$"):
        fs.run(image, depth=narrow, calib=calib)
    with pytest.raises(offnet.InvalidArgument, match=r"points: expected N x C LiDAR points with C in \[3, 16\]"):
        fs.run(image, points=depth, calib=calib)
    want = fs.run(image, depth, calib)
    for got in (fs.run(image, depth=depth, calib=calib), fs.run_many([{"image": image, "depth": depth,
                                                                        "calib": calib}])[0]):
        assert all(np.array_equal(a, b) for a, b in zip(got, want))
    cases = [
        (lambda: fs.run(image, calib=calib), "expected LiDAR points or a depth map: points_or_depth, points= or depth="),
        (lambda: fs.run(image, depth, calib, depth=depth), "points_or_depth, points= and depth= exclude each other"),
        (lambda: fs.run(image, points=narrow, depth=depth, calib=calib), "exclude each other"),
        (lambda: fs.run(image, depth=depth), "calib: expected a calibration path or an offnet.Calib"),
        (lambda: fs.run_many([{"image": image, "depth": depth, "calib": calib, "dpeth": 1}]),
         r"frames\[0\]: unknown key 'dpeth'"),
        (lambda: fs.run_many([{"depth": depth, "calib": calib}]), r"frames\[0\]: image: missing"),
        (lambda: fs.run_many([{"image": image, "calib": calib}]), r"frames\[0\]: expected LiDAR points or a depth"),
        (lambda: fs.run_many(["abc"]), r"frames\[0\]: expected a tuple .* or a dict"),
    ]
    for call, message in cases:
        with pytest.raises(offnet.InvalidArgument, match=message):
            call()


def test_a_checkpoint_path_is_checked_for_the_size_before_its_data(scratch):
    """Freespace(path, size=) checks the model's size rule on the checkpoint's entries, before the
    data is read: a NaN in the data would be refused next, so the size error shows the order."""
    import json
    import struct
    path = os.path.join(scratch, "fusenet_nan.safetensors")
    offnet.random_model("fusenet", seed=1).save(path)
    with open(path, "r+b") as f:
        header_len = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(header_len))
        begin = next(v["data_offsets"][0] for k, v in header.items() if k != "__metadata__" and v["dtype"] == "F32")
        f.seek(8 + header_len + begin)
        f.write(struct.pack("<f", float("nan")))
    with pytest.raises(offnet.InvalidArgument, match=r"size 40x48: network size 40x48 is not a multiple of 16 .*FuseNet"):
        offnet.Freespace(path, size=(40, 48))
    with pytest.raises(offnet.Error, match="NaN"):
        offnet.Freespace(path, size=(64, 64))
