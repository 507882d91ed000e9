"""Shared fixtures of the Python package's tests: the offnet CLI to compare with, a scratch
folder, the bundled frames, a PNG reader for the tool's 8-bit masks, and the validation check:
with OFFNET_VALIDATE=1 a validation message during a call is an offnet.Error (the test fails);
one reported while a device is closed (a leaked object) fails the test after which it came, or
the session."""

import gc
import os
import struct
import subprocess
import zlib

import numpy as np
import pytest

os.environ.setdefault("OFFNET_VALIDATE", "1")  # before any device opens

import offnet  # noqa: E402

ORFD_SEQUENCE = os.path.join(offnet.data_dir(), "orfd-examples", "y0613_1242")


def _take_validation_messages():
    gc.collect()  # objects still holding a device
    return offnet._offnet._take_teardown_validation_messages()


@pytest.fixture(autouse=True)
def no_validation_messages():
    yield
    messages = _take_validation_messages()
    assert not messages, "Vulkan validation at device teardown:\n" + "\n".join(messages)


def pytest_sessionfinish(session, exitstatus):
    offnet.release_devices()
    messages = _take_validation_messages()
    if messages:
        print("\nVulkan validation at device teardown (leaked objects?):\n  " + "\n  ".join(messages))
        session.exitstatus = 1


@pytest.fixture(scope="session")
def scratch(tmp_path_factory):
    path = os.environ.get("OFFNET_PYTHON_SCRATCH")
    if not path:
        return str(tmp_path_factory.mktemp("offnet"))
    os.makedirs(path, exist_ok=True)
    return path


@pytest.fixture(scope="session")
def cli():
    """Runs the offnet CLI (OFFNET_CLI, else the build tree's next to this package); returns stdout."""
    path = os.environ.get("OFFNET_CLI") or os.path.join(os.path.dirname(offnet.__file__), "..", "..", "offnet")
    if not os.access(path, os.X_OK):
        pytest.fail("the offnet CLI is needed for the comparisons: build offnet_cli or set OFFNET_CLI")

    def run(*args):
        done = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        assert done.returncode == 0, f"offnet {' '.join(map(str, args))}:\n{done.stdout}\n{done.stderr}"
        return done.stdout

    return run


def orfd_frames():
    """(timestamp, image, dense depth, calib) paths of the bundled ORFD frames, in timestamp order."""
    names = sorted(f[:-4] for f in os.listdir(os.path.join(ORFD_SEQUENCE, "image_data")))
    return [(n, os.path.join(ORFD_SEQUENCE, "image_data", n + ".png"),
             os.path.join(ORFD_SEQUENCE, "dense_depth", n + ".png"),
             os.path.join(ORFD_SEQUENCE, "calib", n + ".txt")) for n in names]


@pytest.fixture(scope="session")
def orfd_arrays():
    """The bundled ORFD frames as (name, image, depth, calib) arrays and objects."""
    return [(n, offnet.read_image(i), offnet.read_depth(d), offnet.read_calib(c)) for n, i, d, c in orfd_frames()]


def read_png_gray8(path):
    """An 8-bit greyscale, non-interlaced PNG (what the tool writes for masks) as an H x W uint8 array."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    assert (depth, colour, interlace) == (8, 0, 0), f"{path}: not an 8-bit grey non-interlaced PNG"
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, width + 1)
    out = np.zeros((height, width), np.int32)
    prev = np.zeros(width, np.int32)
    for y in range(height):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        if f == 0:
            row = line
        elif f == 1:  # Sub (what OpenCV writes): a running sum along the row
            row = np.cumsum(line) & 255
        elif f == 2:
            row = (line + prev) & 255
        else:  # Average, Paeth: the pixel to the left first, one at a time
            row = np.zeros(width, np.int32)
            for x in range(width):
                a = row[x - 1] if x else 0
                b, c = prev[x], (prev[x - 1] if x else 0)
                if f == 3:
                    p = (a + b) // 2
                else:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                row[x] = (line[x] + p) & 255
        out[y] = prev = row
    return out.astype(np.uint8)
