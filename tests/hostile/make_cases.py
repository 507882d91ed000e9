#!/usr/bin/python3
"""Writes the hostile-input cases of the offnet CLI (issue 13 item 8) into OUT_DIR.

Every file is crafted here with python3 + numpy only (hand-written .npy, PNG, zip, pickle,
legacy torch.save and safetensors encoders), so that each case differs from a valid file in one
controlled way. A handful of cases use real torch.save output; they need torch and are written
as SKIP cases when it is missing (or with --no-torch).

OUT_DIR/cases.json lists the cases; tests/hostile/run_cases.py runs them. Each case:

  id, class          unique name, and the class of the issue it belongs to
  argv               the command; placeholders {bin} (the offnet binary), {cases} (OUT_DIR),
                     {scratch} (an empty folder made for the case), {repo} (the source tree)
  expect_exit        accepted exit codes: 1 bad data / I/O, 2 usage error, 0 only for controls
                     and valid files that must be accepted, 128+N for a signal N the tool handles
  stderr_has         literal strings stderr must contain (the file's name, the flag, the entry)
  stderr_regex       regexes stderr must match (placeholders are substituted, escaped)
  stdout_not_regex   regexes stdout must not match when the run is a usage error (exit 2, or
                     the only exit accepted): no frame may run before it
  absent             paths that must not exist afterwards (outputs of a failed run)
  empty              folders that must not exist or hold no file afterwards
  expect_files       outputs that must exist and be complete (exit-0 cases)
  rss_cap_mb         optional: peak-RSS cap instead of max(512 MB, 50 x the input files)
  fsize_limit        optional: RLIMIT_FSIZE in bytes (a full disk for every output file)
  stdout_to          optional: a path stdout is redirected to (e.g. /dev/full)
  signal             optional: {"name": "SIGINT", "trigger": ...}: sent when a file appears under
                     "file_under", stdout or stderr matches "output", or "delay" s after the tool installed a
                     handler for it ("caught": at most N s of waiting for that)
  cleanup            optional: paths outside the scratch folder a faulty run may create (removed
                     after the checks; only names containing "offnet_hostile")
  skip               optional: why the case cannot run here (shown as SKIP)
  note               what is wrong with the input and what the issue asks for

Usage: /usr/bin/python3 tests/hostile/make_cases.py --out DIR [--no-torch]
"""
import argparse
import json
import math
import os
import pickle
import re
import shutil
import struct
import sys
import zlib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
SPEC_B1 = REPO / "tests" / "fixtures" / "spec" / "state_dict_mit_b1.txt"
FIXTURES = "{repo}/tests/fixtures/checkpoint"
ORFD_EXAMPLES = "{repo}/data/orfd-examples/y0613_1242"

# Frames of the sensor cases: small, so that each run takes well under a second on lavapipe.
W, H = 160, 96
NET = "64x64"  # network size of every run (multiple of 32)


# ---------------------------------------------------------------------------------------------
# Encoders
# ---------------------------------------------------------------------------------------------

def npy_bytes(arr=None, *, descr="'<f4'", fortran="False", shape=None, header=None, version=(1, 0),
              hlen_delta=0, magic=b"\x93NUMPY", data=None, trailing=b"", pad=True):
    """A .npy file. `header` replaces the whole dict text; `hlen_delta` makes the header-length
    field lie; `data` replaces the array bytes."""
    if header is None:
        shp = tuple(arr.shape) if shape is None else shape
        shape_s = shp if isinstance(shp, str) else repr(tuple(shp))
        header = "{'descr': %s, 'fortran_order': %s, 'shape': %s, }" % (descr, fortran, shape_s)
    hb = header.encode("latin-1") if isinstance(header, str) else header
    len_size = 2 if version[0] == 1 else 4
    if pad:
        total = len(magic) + 2 + len_size + len(hb) + 1
        hb += b" " * ((64 - total % 64) % 64) + b"\n"
    hlen = len(hb) + hlen_delta
    field = struct.pack("<H", hlen & 0xFFFF) if len_size == 2 else struct.pack("<I", hlen & 0xFFFFFFFF)
    if data is None:
        data = b"" if arr is None else np.ascontiguousarray(arr).tobytes()
    return magic + bytes(version) + field + hb + data + trailing


def png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(arr, bitdepth=None):
    """PNG of an HxW (gray) or HxWxC (C = 3 RGB, 4 RGBA) uint8/uint16 array, filter 0."""
    if bitdepth is None:
        bitdepth = 16 if arr.dtype == np.uint16 else 8
    h, w = arr.shape[:2]
    ch = 1 if arr.ndim == 2 else arr.shape[2]
    ctype = {1: 0, 2: 4, 3: 2, 4: 6}[ch]
    a = arr.astype(">u2" if bitdepth == 16 else "u1").reshape(h, -1)
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bitdepth, ctype, 0, 0, 0)) +
            png_chunk(b"IDAT", zlib.compress(raw, 6)) + png_chunk(b"IEND", b""))


def png_bomb(path, w, h):
    """A valid w x h RGB PNG of zeros, compressed about 1000:1, written without holding it raw."""
    comp = zlib.compressobj(9)
    row = b"\x00" * (1 + 3 * w)
    block = row * 64
    parts = []
    for y in range(0, h, 64):
        parts.append(comp.compress(block if y + 64 <= h else row * (h - y)))
    parts.append(comp.flush())
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(png_chunk(b"IDAT", b"".join(parts)))
        f.write(png_chunk(b"IEND", b""))


def write_blob(f, blob):
    """Writes bytes or an array; a big all-zero array becomes a hole (sparse file)."""
    if isinstance(blob, np.ndarray):
        if blob.nbytes >= 65536 and not blob.any():
            f.seek(blob.nbytes, 1)
            return
        blob = np.ascontiguousarray(blob).tobytes()
    f.write(blob)


def finish_sparse(f):
    f.truncate(f.tell())


# --- pickle (protocol 2, the opcodes torch.save emits) ---------------------------------------

def p_int(v):
    if 0 <= v < 256:
        return b"K" + bytes([v])
    if 0 <= v < 65536:
        return b"M" + struct.pack("<H", v)
    if -2**31 <= v < 2**31:
        return b"J" + struct.pack("<i", v)
    n = (v.bit_length() + 8) // 8
    return b"\x8a" + bytes([n]) + v.to_bytes(n, "little", signed=True)


def p_str(s):
    b = s.encode("utf-8", "surrogatepass")
    return b"X" + struct.pack("<I", len(b)) + b


def p_tuple(items):
    items = list(items)
    if not items:
        return b")"
    if len(items) <= 3:
        return b"".join(items) + [b"\x85", b"\x86", b"\x87"][len(items) - 1]
    return b"(" + b"".join(items) + b"t"


def p_global(module, name):
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def p_tensor(t, legacy=False):
    """t: dict(type, key, numel, offset, size, stride)."""
    pid = [p_str("storage"), p_global("torch", t["type"]), p_str(t["key"]), p_str("cpu"), p_int(t["numel"])]
    if legacy:
        pid.append(b"N")
    return (p_global("torch._utils", "_rebuild_tensor_v2") + b"(" + p_tuple(pid) + b"Q" + p_int(t["offset"]) +
            p_tuple(p_int(x) for x in t["size"]) + p_tuple(p_int(x) for x in t["stride"]) + b"\x89" +
            p_global("collections", "OrderedDict") + b")R" + b"tR")


def p_state_dict(tensors, legacy=False, extra=b""):
    """tensors: list of (name, tensor dict); extra: raw key/value pickle appended to SETITEMS."""
    body = b"".join(p_str(name) + p_tensor(t, legacy) for name, t in tensors) + extra
    out = b"\x80\x02" + p_global("collections", "OrderedDict") + b")R"
    if body:
        out += b"(" + body + b"u"
    return out + b"."


STORAGE_TYPES = {np.dtype("<f4"): "FloatStorage", np.dtype("<i8"): "LongStorage", np.dtype("<f8"): "DoubleStorage",
                 np.dtype("<f2"): "HalfStorage"}


def contiguous_strides(shape):
    st, acc = [], 1
    for s in reversed(shape):
        st.append(acc)
        acc *= s
    return list(reversed(st))


def torch_layout(entries):
    """entries: list of (name, array) -> (tensor list, storages dict key -> array), one storage each."""
    tensors, storages = [], {}
    for i, (name, a) in enumerate(entries):
        key = str(i)
        storages[key] = np.ascontiguousarray(a).reshape(-1)
        tensors.append((name, dict(type=STORAGE_TYPES[a.dtype], key=key, numel=int(a.size), offset=0,
                                   size=list(a.shape), stride=contiguous_strides(a.shape))))
    return tensors, storages


# --- zip ----------------------------------------------------------------------------------------

class ZipWriter:
    """A minimal zip writer with control over every header field; stored entries of big zero
    arrays become holes."""

    def __init__(self, path):
        self.f = open(path, "wb")
        self.central = []

    def add(self, name, data, method=0, usize=None, csize=None, crc=None, central_usize=None,
            central_csize=None, central_crc=None):
        nb = name.encode() if isinstance(name, str) else name
        if isinstance(data, np.ndarray):
            raw_len = data.nbytes
            zero = data.nbytes >= 65536 and not data.any()
            raw = None if zero else np.ascontiguousarray(data).tobytes()
            real_crc = zlib.crc32(bytes(raw_len)) if zero else zlib.crc32(raw)
        else:
            raw, raw_len, zero, real_crc = data, len(data), False, zlib.crc32(data)
        if method == 8:
            if raw is None:
                raw = bytes(raw_len)
            c = zlib.compressobj(6, zlib.DEFLATED, -15)
            stored = c.compress(raw) + c.flush()
            zero = False
        else:
            stored = raw
        crc = real_crc if crc is None else crc
        usize = raw_len if usize is None else usize
        csize = (raw_len if method == 0 else len(stored)) if csize is None else csize
        off = self.f.tell()
        self.f.write(struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, method, 0, 0x21, crc & 0xFFFFFFFF,
                                 csize & 0xFFFFFFFF, usize & 0xFFFFFFFF, len(nb), 0) + nb)
        if zero:
            self.f.seek(raw_len, 1)
        else:
            self.f.write(stored)
        self.central.append((nb, method, crc if central_crc is None else central_crc,
                             csize if central_csize is None else central_csize,
                             usize if central_usize is None else central_usize, off))

    def close(self, entry_count=None, cd_offset_delta=0):
        start = self.f.tell()
        for nb, method, crc, csize, usize, off in self.central:
            self.f.write(struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, method, 0, 0x21,
                                     crc & 0xFFFFFFFF, csize & 0xFFFFFFFF, usize & 0xFFFFFFFF, len(nb), 0, 0, 0, 0,
                                     0, off) + nb)
        size = self.f.tell() - start
        n = len(self.central) if entry_count is None else entry_count
        self.f.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, n & 0xFFFF, n & 0xFFFF, size,
                                 (start + cd_offset_delta) & 0xFFFFFFFF, 0))
        self.f.close()


def write_torch_zip(path, tensors=None, storages=None, pkl=None, folder="archive", skip_keys=(),
                    extra_entries=(), storage_opts=None, byteorder=b"little"):
    z = ZipWriter(path)
    z.add(folder + "/data.pkl", pkl if pkl is not None else p_state_dict(tensors))
    if byteorder is not None:
        z.add(folder + "/byteorder", byteorder)
    for key, arr in (storages or {}).items():
        if key in skip_keys:
            continue
        z.add(folder + "/data/" + key, arr, **((storage_opts or {}).get(key, {})))
    for name, data in extra_entries:
        z.add(name, data)
    z.add(folder + "/version", b"3\n")
    z.close()


def tiny_zip(path, pkl, storages=None, **kw):
    write_torch_zip(path, pkl=pkl, storages=storages or {}, **kw)


# --- legacy torch.save --------------------------------------------------------------------------

LEGACY_MAGIC = b"\x80\x02\x8a\x0al\xfc\x9cF\xf9 j\xa8P\x19."
LEGACY_VERSION = b"\x80\x02M\xe9\x03."
SYS_INFO = {"protocol_version": 1001, "little_endian": True, "type_sizes": {"short": 2, "int": 4, "long": 4}}


def write_legacy(path, tensors=None, storages=None, obj=None, keys=None, counts=None, sys_info=None,
                 version=LEGACY_VERSION, trailing=b""):
    storages = storages or {}
    keys = list(storages.keys()) if keys is None else keys
    with open(path, "wb") as f:
        f.write(LEGACY_MAGIC + version + pickle.dumps(SYS_INFO if sys_info is None else sys_info, protocol=2))
        f.write(obj if obj is not None else p_state_dict(tensors, legacy=True))
        f.write(pickle.dumps(keys, protocol=2))
        for k in keys:
            arr = storages.get(k, np.zeros(0, "<f4"))
            n = (counts or {}).get(k, arr.size)
            f.write(struct.pack("<q", n))
            write_blob(f, arr)
        f.write(trailing)
        finish_sparse(f)


# --- safetensors --------------------------------------------------------------------------------

ST_DTYPES = {np.dtype("<f4"): "F32", np.dtype("<i8"): "I64", np.dtype("<f8"): "F64", np.dtype("<f2"): "F16"}


def st_layout(entries):
    """-> (header items [(name, dict)], blobs): contiguous, in entry order."""
    items, blobs, off = [], [], 0
    for name, a in entries:
        items.append((name, {"dtype": ST_DTYPES[a.dtype], "shape": list(a.shape), "data_offsets": [off, off + a.nbytes]}))
        blobs.append(np.ascontiguousarray(a))
        off += a.nbytes
    return items, blobs


def st_header_text(items, metadata='{"format":"pt"}'):
    """The JSON header; metadata is JSON text (str, or bytes to put raw bytes in it)."""
    if isinstance(metadata, str):
        metadata = metadata.encode()
    parts = ([b'"__metadata__":' + metadata] if metadata is not None else [])
    for name, d in items:
        parts.append((json.dumps(name) + ":" + (d if isinstance(d, str) else json.dumps(d, separators=(",", ":"))))
                     .encode())
    return b"{" + b",".join(parts) + b"}"


def write_safetensors(path, items, blobs, metadata='{"format":"pt"}', header=None, header_len=None, len_field=None,
                      low_bits=None, trailing=b"", data_size=None):
    """low_bits (value, mask): pad the header so that header_len & mask == value."""
    text = st_header_text(items, metadata) if header is None else header
    if header_len is None:
        header_len = len(text) + (8 - len(text) % 8) % 8
        if low_bits is not None:
            value, mask = low_bits
            while header_len & mask != value:
                header_len += 8
    text = text + b" " * (header_len - len(text))
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", header_len if len_field is None else len_field))
        f.write(text)
        for b in blobs:
            write_blob(f, b)
        f.write(trailing)
        if data_size is not None:
            f.seek(8 + header_len + data_size)
        finish_sparse(f)


# ---------------------------------------------------------------------------------------------
# Base data: a MiT-b1 OFF-Net state_dict, a small frame, datasets
# ---------------------------------------------------------------------------------------------

def b1_spec():
    ents = []
    for line in SPEC_B1.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, dtype, shape = line.split()
        ents.append((name, dtype, () if shape == "scalar" else tuple(int(x) for x in shape.split("x"))))
    return ents


def b1_entries(seed=0):
    """Every entry of the published b1 checkpoint: small tensors random (norm weights near 1,
    running_var > 0), big ones zero (written as holes: 57 MB files that take no disk)."""
    rng = np.random.default_rng(seed)
    out = []
    for name, dtype, shape in b1_spec():
        if dtype == "int64":
            out.append((name, np.full(shape, 1000, "<i8")))
            continue
        n = int(np.prod(shape)) if shape else 1
        norm = "norm" in name or ".bn." in name
        if name.endswith("running_var") or (norm and name.endswith(".weight")):
            a = rng.uniform(0.8, 1.2, shape)
        elif n <= 4096:
            a = rng.uniform(-0.1, 0.1, shape)
        else:
            a = np.zeros(shape)
        out.append((name, np.asarray(a, "<f4")))
    return out


def with_value(entries, name, flat_index, value):
    out = []
    found = False
    for n, a in entries:
        if n == name:
            a = a.copy()
            a.reshape(-1)[flat_index] = value
            found = True
        out.append((n, a))
    assert found, name
    return out


def camera():
    fx = fy = 1480.0 * W / 1280.0
    cx, cy = W / 2.0 - 0.5, H / 2.0 + 10.0 * H / 720.0
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    R0 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)  # car (x right, y fwd, z up) -> camera
    p = np.deg2rad(5.0)
    Rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    R = Rx @ R0
    c = np.array([0.0, 0.0, 1.6])
    return K, R, -R @ c, c


def orfd_calib_text(K, R, T, cam_k=None, extra=""):
    RT = np.eye(4)
    RT[:3, :3], RT[:3, 3] = R, T
    f = lambda a: " ".join("%.10g" % v for v in np.asarray(a).reshape(-1))
    return ("cam_K: %s\ncam_RT: %s\nlidar_R: %s\nlidar_T: %s\n" %
            (cam_k if cam_k is not None else f(K), f(RT), f(np.eye(3)), f(np.zeros(3)))) + extra


def kitti_calib_text(K, p2=None, r0=None, tr=None, extra=""):
    P2 = np.zeros((3, 4))
    P2[:, :3] = K
    f = lambda a: " ".join("%.12e" % v for v in np.asarray(a).reshape(-1))
    Tr = np.array([[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0]], dtype=float)  # velo (x fwd, y left, z up) -> cam
    lines = []
    lines.append("P2: " + (p2 if p2 is not None else f(P2)))
    lines.append("R0_rect: " + (r0 if r0 is not None else f(np.eye(3))))
    lines.append("Tr_velo_to_cam: " + (tr if tr is not None else f(Tr)))
    return "\n".join(lines) + "\n" + extra


def make_frame():
    """A flat ground plane 1.6 m below a camera pitched down by 5 degrees, at W x H."""
    K, R, T, c = camera()
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    d_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    d = d_cam @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[..., 2] < -1e-9, -c[2] / d[..., 2], np.inf)
    depth = np.where(t < 60, t, 0.0)
    rng = np.random.default_rng(5)
    img = np.zeros((H, W, 3), np.uint8)
    ground = depth > 0
    img[~ground] = (120, 170, 230)
    noise = rng.integers(0, 40, (H, W))
    img[..., 0] = np.where(ground, 90 + noise, img[..., 0])
    img[..., 1] = np.where(ground, 100 + noise, img[..., 1])
    img[..., 2] = np.where(ground, 70 + noise // 2, img[..., 2])
    gt = np.zeros((H, W, 3), np.uint8)
    gt[(depth > 0) & (depth < 30)] = 255
    # LiDAR: ground points on a grid in the car frame (LiDAR frame = car frame), 5 floats each.
    xs, ys = np.meshgrid(np.arange(-15, 15.01, 0.5), np.arange(3, 40.01, 0.5))
    pts = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size), np.ones(xs.size), np.zeros(xs.size)], -1)
    kitti_pts = np.stack([ys.ravel(), -xs.ravel(), np.full(xs.size, -1.6), np.ones(xs.size)], -1)
    return dict(K=K, R=R, T=T, image=img, depth=np.round(depth * 256).astype(np.uint16), gt=gt,
                lidar=pts.astype("<f4"), kitti_lidar=kitti_pts.astype("<f4"),
                kitti_depth=np.round(depth * 1000).clip(0, 65535).astype(np.uint16))


def write_sequence(root, frame, stamps, gt=None, image=None, depth=None):
    """ORFD layout ROOT/testing/seq0/{image_data,dense_depth,calib,gt_image}/."""
    seq = Path(root) / "testing" / "seq0"
    for sub in ("image_data", "dense_depth", "calib", "gt_image"):
        (seq / sub).mkdir(parents=True, exist_ok=True)
    for ts in stamps:
        (seq / "image_data" / (ts + ".png")).write_bytes(png_bytes(frame["image"] if image is None else image))
        (seq / "dense_depth" / (ts + ".png")).write_bytes(png_bytes(frame["depth"] if depth is None else depth, 16))
        (seq / "calib" / (ts + ".txt")).write_text(orfd_calib_text(frame["K"], frame["R"], frame["T"]))
        (seq / "gt_image" / (ts + "_fillcolor.png")).write_bytes(png_bytes(frame["gt"] if gt is None else gt))
    return seq


# ---------------------------------------------------------------------------------------------
# The case list
# ---------------------------------------------------------------------------------------------

class Suite:
    def __init__(self, out):
        self.out = Path(out)
        self.cases = []

    def path(self, rel):
        p = self.out / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def file(self, rel, data=None):
        """Writes data (bytes or str) to OUT/rel and returns its placeholder path."""
        p = self.path(rel)
        if data is not None:
            p.write_bytes(data if isinstance(data, (bytes, bytearray)) else data.encode("latin-1"))
        return "{cases}/" + rel

    def add(self, id, cls, argv, expect_exit=(1,), stderr_has=(), stderr_regex=(), absent=(), empty=(),
            expect_files=(), note="", **extra):
        assert not any(c["id"] == id for c in self.cases), id
        case = dict(id=id, **{"class": cls}, argv=list(argv), expect_exit=list(expect_exit),
                    stderr_has=list(stderr_has), stderr_regex=list(stderr_regex), absent=list(absent),
                    empty=list(empty), expect_files=list(expect_files), note=note)
        case.update({k: v for k, v in extra.items() if v is not None})
        self.cases.append(case)


def base(name):
    return name.rsplit("/", 1)[-1]


# Command builders: each returns (argv, absent, empty) for a failing run.
def net(weights, rgb, sn, device="cpu", second="--sn"):
    out = "{scratch}/logits.npy"
    argv = ["{bin}", "net", "--weights", weights, "--rgb", rgb, second, sn, "--out", out]
    if device:
        argv += ["--device", device]
    return argv, [out], []


def convert(src):
    out = "{scratch}/out.safetensors"
    return ["{bin}", "convert", src, out], [out], []


def infer_frame(image, calib, depth=None, lidar=None, extra=()):
    argv = ["{bin}", "infer", "--model", "geometric", "--size", NET, "--image", image, "--calib", calib]
    argv += ["--depth", depth] if depth else ["--lidar", lidar]
    return argv + ["--out", "{scratch}/out"] + list(extra), [], ["{scratch}/out"]


def eval_data(data, extra=()):
    argv = ["{bin}", "eval", "--model", "geometric", "--size", NET, "--data", data, "--json", "{scratch}/eval.json",
            "--masks", "{scratch}/masks"] + list(extra)
    return argv, ["{scratch}/eval.json"], ["{scratch}/masks"]


def depth_cmd(lidar, calib, fmt="orfd", extra=()):
    argv = ["{bin}", "depth", "--lidar", lidar, "--calib", calib, "--format", fmt, "--size", "%dx%d" % (W, H),
            "--sparse", "{scratch}/sparse.png", "--dense", "{scratch}/dense.png"] + list(extra)
    return argv, ["{scratch}/sparse.png", "{scratch}/dense.png"], []


def normals_cmd(depth, calib, fmt="orfd", extra=()):
    argv = ["{bin}", "normals", "--depth", depth, "--calib", calib, "--format", fmt, "--out", "{scratch}/n.npy",
            "--png", "{scratch}/n.png"] + list(extra)
    return argv, ["{scratch}/n.npy", "{scratch}/n.png"], []


def fail(s, id, cls, cmd, names, note, expect_exit=(1,), regex=(), **kw):
    argv, absent, empty = cmd
    s.add(id, cls, argv, expect_exit=expect_exit, stderr_has=names, stderr_regex=regex, absent=absent, empty=empty,
          note=note, **kw)


def index_regex(flat, multi):
    """The first bad index, written flat or as a multi-index in any bracket style."""
    return r"(\b%d\b|%s)" % (flat, r"\D{1,3}".join(str(i) for i in multi))


def build(s, use_torch):
    rng = np.random.default_rng(1)
    rgb = rng.uniform(0, 1, (1, 3, 64, 64)).astype("<f4")
    sn = rng.uniform(-1, 1, (1, 3, 64, 64)).astype("<f4")
    RGB = s.file("npy/rgb.npy", npy_bytes(rgb))
    SN = s.file("npy/sn.npy", npy_bytes(sn))

    # -- the b1 checkpoint in the three formats ------------------------------------------------
    b1 = b1_entries()
    items, blobs = st_layout(b1)
    B1ST = "{cases}/ckpt/b1.safetensors"
    write_safetensors(s.path("ckpt/b1.safetensors"), items, blobs)
    tensors, storages = torch_layout(b1)
    B1ZIP = "{cases}/ckpt/b1_zip.pth"
    write_torch_zip(s.path("ckpt/b1_zip.pth"), tensors, storages)
    B1LEG = "{cases}/ckpt/b1_legacy.pth"
    write_legacy(s.path("ckpt/b1_legacy.pth"), tensors, storages)

    # -- the frame -------------------------------------------------------------------------------
    fr = make_frame()
    IMG = s.file("frame/image.png", png_bytes(fr["image"]))
    DEP = s.file("frame/depth.png", png_bytes(fr["depth"], 16))
    CAL = s.file("frame/calib.txt", orfd_calib_text(fr["K"], fr["R"], fr["T"]))
    LID = s.file("frame/lidar.bin", fr["lidar"].tobytes())
    KCAL = s.file("frame/kitti_calib.txt", kitti_calib_text(fr["K"]))
    KLID = s.file("frame/kitti_lidar.bin", fr["kitti_lidar"].tobytes())
    KDEP = s.file("frame/kitti_depth.png", png_bytes(fr["kitti_depth"], 16))
    stamps = ["1000000000001", "1000000000002"]
    write_sequence(s.out / "ds_good", fr, stamps)
    DS_GOOD = "{cases}/ds_good"

    # ========================= controls: the base files and commands work ======================
    ctl = "control"
    s.add("control.net_b1_safetensors_cpu", ctl, net(B1ST, RGB, SN)[0], expect_exit=[0],
          expect_files=["{scratch}/logits.npy"], note="the base checkpoint and inputs of the npy/weight cases")
    s.add("control.net_b1_safetensors_device", ctl, net(B1ST, RGB, SN, device=None)[0], expect_exit=[0],
          expect_files=["{scratch}/logits.npy"], note="the same on the default Vulkan device")
    s.add("control.convert_b1_safetensors", ctl, convert(B1ST)[0], expect_exit=[0],
          expect_files=["{scratch}/out.safetensors"], note="base of the safetensors cases")
    s.add("control.convert_b1_zip", ctl, convert(B1ZIP)[0], expect_exit=[0], expect_files=["{scratch}/out.safetensors"],
          note="the hand-built torch zip (base of the zip cases) loads")
    s.add("control.convert_b1_legacy", ctl, convert(B1LEG)[0], expect_exit=[0],
          expect_files=["{scratch}/out.safetensors"], note="the hand-built legacy torch.save file loads")
    s.add("control.net_b1_zip_cpu", ctl, net(B1ZIP, RGB, SN)[0], expect_exit=[0], expect_files=["{scratch}/logits.npy"])
    s.add("control.infer_frame_depth", ctl, infer_frame(IMG, CAL, depth=DEP)[0], expect_exit=[0],
          expect_files=["{scratch}/out/image_mask.png", "{scratch}/out/image_overlay.png"],
          note="base of the image/calib cases")
    s.add("control.infer_frame_lidar", ctl, infer_frame(IMG, CAL, lidar=LID)[0], expect_exit=[0],
          expect_files=["{scratch}/out/image_mask.png"], note="base of the LiDAR cases")
    s.add("control.infer_frame_b1", ctl, infer_frame(IMG, CAL, depth=DEP)[0][:2] + ["--weights", B1ST] +
          infer_frame(IMG, CAL, depth=DEP)[0][4:], expect_exit=[0], expect_files=["{scratch}/out/image_prob.png"])
    s.add("control.depth_orfd", ctl, depth_cmd(LID, CAL)[0], expect_exit=[0],
          expect_files=["{scratch}/sparse.png", "{scratch}/dense.png"])
    s.add("control.depth_kitti", ctl, depth_cmd(KLID, KCAL, "kitti")[0], expect_exit=[0],
          expect_files=["{scratch}/sparse.png", "{scratch}/dense.png"])
    s.add("control.normals_orfd", ctl, normals_cmd(DEP, CAL)[0], expect_exit=[0],
          expect_files=["{scratch}/n.npy", "{scratch}/n.png"])
    s.add("control.normals_kitti", ctl, normals_cmd(KDEP, KCAL, "kitti")[0], expect_exit=[0],
          expect_files=["{scratch}/n.npy"])
    s.add("control.eval_ds_good", ctl, eval_data(DS_GOOD, ["--strict"])[0], expect_exit=[0],
          expect_files=["{scratch}/eval.json"], note="base of the eval cases")
    s.add("control.eval_protocol_full", ctl, eval_data(DS_GOOD, ["--protocol", "full"])[0], expect_exit=[0],
          expect_files=["{scratch}/eval.json"])

    # ========================= .npy =============================================================
    def npy_case(id, data, note, names=None, regex=(), flag="--rgb", **kw):
        p = s.file("npy/%s.npy" % id, data)
        args = (B1ST, p, SN) if flag == "--rgb" else (B1ST, RGB, p)
        fail(s, "npy." + id, "npy", net(*args), [base(p)] if names is None else names, note, regex=regex, **kw)
        return p

    hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 3, 64, 64), }"
    npy_case("empty_file", b"", "0-byte file")
    npy_case("magic_only", b"\x93NUMPY", "6 bytes: the magic string alone")
    npy_case("bad_magic", npy_bytes(rgb, magic=b"\x93NUMPZ"), "magic \\x93NUMPZ")
    npy_case("text_file", b"hello, I am not a numpy file\n" * 4, "a text file named .npy")
    npy_case("version_9", npy_bytes(rgb, version=(9, 0)), "format version 9.0 (only 1, 2, 3 exist): accepted today")
    npy_case("version_0", npy_bytes(rgb, version=(0, 0)), "format version 0.0")
    npy_case("version_1_minor_7", npy_bytes(rgb, version=(1, 7)), "format version 1.7 (minor must be 0)")
    npy_case("header_len_short_20", npy_bytes(rgb, hlen_delta=-20),
             "header length 20 bytes short: the header no longer ends in '\\n' and the data is read shifted by 20 bytes")
    npy_case("header_len_short_1", npy_bytes(rgb, hlen_delta=-1), "header length 1 byte short")
    npy_case("header_len_long_20", npy_bytes(rgb, hlen_delta=20), "header length 20 bytes long: data 20 bytes short")
    npy_case("header_len_zero", npy_bytes(rgb, header=b"", pad=False), "header length 0 (no dict), data follows")
    npy_case("header_len_beyond_file", npy_bytes(rgb, version=(2, 0), hlen_delta=10**6),
             "v2 header length 1 MB past the end of the file")
    npy_case("header_len_4g", npy_bytes(rgb, version=(2, 0), hlen_delta=0xFFFFFFF0 - 0x80),
             "v2 header length near 4 GiB in a 49 kB file (must not be allocated)")
    npy_case("truncated_header", npy_bytes(rgb)[:40], "file ends inside the header")
    npy_case("truncated_data", npy_bytes(rgb)[:-4], "last 4 data bytes missing")
    npy_case("truncated_data_half", npy_bytes(rgb)[:128 + rgb.nbytes // 2], "half the data missing")
    npy_case("trailing_bytes_16", npy_bytes(rgb, trailing=b"\0" * 16), "16 bytes after the data: accepted today")
    npy_case("trailing_bytes_1", npy_bytes(rgb, trailing=b"x"), "1 byte after the data")
    npy_case("dim_64abc", npy_bytes(rgb, shape="(1, 3, 64abc, 64)"), "dimension '64abc' (stoll takes 64): accepted today")
    npy_case("dim_float", npy_bytes(rgb, shape="(1, 3, 64.0, 64)"), "dimension '64.0'")
    npy_case("dim_negative", npy_bytes(rgb, shape="(1, 3, -64, 64)"), "negative dimension")
    npy_case("dim_hex", npy_bytes(rgb, shape="(1, 3, 0x40, 64)"), "dimension written in hex")
    npy_case("dim_empty_items", npy_bytes(rgb, shape="(1, 3,, 64, 64)"), "an empty item in the shape tuple")
    npy_case("dim_int64_overflow", npy_bytes(rgb, shape="(1, 3, 99999999999999999999999, 64)"),
             "a dimension beyond int64")
    npy_case("shape_overflow_2_62", npy_bytes(None, shape="(1, 3, 4611686018427387904, 4611686018427387904)"),
             "shape (1,3,2^62,2^62): the element count overflows int64 (segfaults today)")
    npy_case("shape_overflow_wraps_to_small", npy_bytes(rgb, shape="(1, 3, 4294967296, 4294967296)"),
             "shape (1,3,2^32,2^32): numel wraps to 0 mod 2^64 (a checked multiply must catch it)")
    p = s.file("npy/shape_wraps_to_valid_count.npy", npy_bytes(rgb, shape="(1, 3, 4611686018427387968, 64)"))
    fail(s, "npy.shape_wraps_to_valid_count_cpu", "npy", net(B1ST, p, p), [base(p)],
         "shape (1,3,2^62+64,64) as --rgb and --sn: the element count wraps to 12288 = the data present, an int "
         "cast makes H 64 (segfaults before the fix)")
    fail(s, "npy.shape_wraps_to_valid_count_device", "npy", net(B1ST, p, p, device=None), [base(p)],
         "the same on the Vulkan device")
    npy_case("shape_3g_in_192_bytes", npy_bytes(None, shape="(1, 3, 16384, 16384)"),
             "a 192-byte file declaring 3.2 GB of data: must be refused before allocating (allocates 3.2 GB today)")
    npy_case("shape_zero_dim", npy_bytes(None, shape="(1, 3, 0, 64)"), "a zero dimension",
             regex=[r"shape_zero_dim\.npy|--rgb|\brgb\b"], names=[])
    npy_case("shape_rank0", npy_bytes(np.float32(1.0).reshape(()), shape="()"), "a 0-d array",
             names=[], regex=[r"shape_rank0\.npy|--rgb|\brgb\b"])
    npy_case("shape_rank5", npy_bytes(rgb.reshape(1, 1, 3, 64, 64)), "a rank-5 array",
             names=[], regex=[r"shape_rank5\.npy|--rgb|\brgb\b"])
    npy_case("shape_not_tuple", npy_bytes(rgb, shape="[1, 3, 64, 64]"), "shape written as a list")
    npy_case("shape_unclosed", npy_bytes(rgb, shape="(1, 3, 64, 64"), "shape tuple not closed")
    npy_case("descr_f8", npy_bytes(rgb.astype("<f8"), descr="'<f8'"), "float64 data")
    npy_case("descr_big_endian", npy_bytes(rgb.astype(">f4"), descr="'>f4'"), "big-endian float32")
    npy_case("descr_i4", npy_bytes(rgb.astype("<i4"), descr="'<i4'"), "int32 data")
    npy_case("descr_structured", npy_bytes(rgb, descr="[('a', '<f4')]"), "a structured dtype")
    npy_case("fortran_true", npy_bytes(rgb, fortran="True"), "Fortran order")
    npy_case("fortran_garbage", npy_bytes(rgb, fortran="Maybe"), "fortran_order neither True nor False")
    npy_case("no_descr", npy_bytes(rgb, header="{'fortran_order': False, 'shape': (1, 3, 64, 64), }"), "no 'descr' key")
    npy_case("no_shape", npy_bytes(rgb, header="{'descr': '<f4', 'fortran_order': False, }"), "no 'shape' key")
    npy_case("no_fortran", npy_bytes(rgb, header="{'descr': '<f4', 'shape': (1, 3, 64, 64), }"), "no 'fortran_order' key")
    npy_case("extra_key", npy_bytes(rgb, header="{'descr': '<f4', 'fortran_order': False, 'shape': (1, 3, 64, 64), "
                                                "'extra': 1, }"), "an extra header key (numpy refuses such files)")
    npy_case("duplicate_shape_key", npy_bytes(rgb, header="{'descr': '<f4', 'fortran_order': False, 'shape': "
                                                          "(1, 3, 64, 64), 'shape': (1, 3, 32, 128), }"),
             "'shape' twice with different values (Python keeps the last, a find() the first)")
    npy_case("duplicate_descr_key", npy_bytes(rgb, header="{'descr': '<f4', 'descr': '<f8', 'fortran_order': "
                                                          "False, 'shape': (1, 3, 64, 64), }"), "'descr' twice")
    npy_case("header_not_dict", npy_bytes(rgb, header="print('hello')"), "header is not a dict literal")
    npy_case("header_nul_bytes", npy_bytes(rgb, header=hdr.replace("'fortran_order'", "'fortran\0order'")),
             "NUL byte inside a key")
    npy_case("header_key_in_value", npy_bytes(rgb, header="{'descr': \"'shape': (1, 3, 64, 64)\", 'fortran_order': "
                                                          "False, 'shape': (1, 3, 64, 64), }"),
             "the 'descr' value is a string that itself contains 'shape': ...")
    nan_rgb = rgb.copy()
    nan_rgb.reshape(-1)[4229] = np.nan  # [0, 1, 2, 5]
    npy_case("nan_in_rgb", npy_bytes(nan_rgb), "NaN at flat index 4229 = [0, 1, 2, 5]: exit 0 today",
             regex=[index_regex(4229, (0, 1, 2, 5))])
    inf_sn = sn.copy()
    inf_sn.reshape(-1)[77] = np.inf  # [0, 0, 1, 13]
    npy_case("inf_in_sn", npy_bytes(inf_sn), "+Inf at flat index 77 = [0, 0, 1, 13] of the normals", flag="--sn",
             regex=[index_regex(77, (0, 0, 1, 13))])
    ninf = rgb.copy()
    ninf.reshape(-1)[0] = -np.inf
    npy_case("neg_inf_in_rgb_first", npy_bytes(ninf), "-Inf at index 0")
    p = s.file("npy/nan_in_sn_device.npy", npy_bytes(np.where(np.arange(sn.size).reshape(sn.shape) == 9000, np.nan, sn)
                                                    .astype("<f4")))
    fail(s, "npy.nan_in_sn_device", "npy", net(B1ST, RGB, p, device=None), [base(p)],
         "NaN at flat index 9000 = [0, 2, 12, 40] of the normals, on the Vulkan device",
         regex=[index_regex(9000, (0, 2, 12, 40))])
    small = rng.uniform(0, 1, (1, 3, 32, 32)).astype("<f4")
    npy_case("size_mismatch_rgb_sn", npy_bytes(small), "rgb 32x32 but sn 64x64", names=[],
             regex=[r"size_mismatch_rgb_sn\.npy|--rgb|\brgb\b"])
    p60 = s.file("npy/sn_60x60.npy", npy_bytes(rng.uniform(-1, 1, (1, 3, 60, 60)).astype("<f4")))
    p = s.file("npy/size_not_multiple_32.npy", npy_bytes(rng.uniform(0, 1, (1, 3, 60, 60)).astype("<f4")))
    fail(s, "npy.size_not_multiple_32", "npy", net(B1ST, p, p60), [], "rgb and sn both 60x60 (sizes must be "
         "multiples of 32)", regex=[r"size_not_multiple_32\.npy|--rgb|\brgb\b", r"60x60|\b60\b"])
    npy_case("two_channels", npy_bytes(rng.uniform(0, 1, (1, 2, 64, 64)).astype("<f4")), "1x2xHxW rgb", names=[],
             regex=[r"two_channels\.npy|--rgb|\brgb\b"])
    s.path("npy/a_directory.npy").mkdir(exist_ok=True)
    fail(s, "npy.directory", "npy", net(B1ST, "{cases}/npy/a_directory.npy", SN), ["a_directory.npy"],
         "a directory given as --rgb: must say 'is a directory'", regex=[r"(?i)is a directory"])
    fail(s, "npy.missing", "npy", net(B1ST, "{cases}/npy/no_such_file.npy", SN), ["no_such_file.npy"], "missing file")
    s.add("valid.npy_version_2", "valid", net(B1ST, s.file("npy/v2.npy", npy_bytes(rgb, version=(2, 0))), SN)[0],
          expect_exit=[0], expect_files=["{scratch}/logits.npy"], note="format 2.0 (u32 header length) is valid")
    s.add("valid.npy_version_3", "valid", net(B1ST, s.file("npy/v3.npy", npy_bytes(rgb, version=(3, 0))), SN)[0],
          expect_exit=[0], expect_files=["{scratch}/logits.npy"], note="format 3.0 (utf-8 header) is valid")
    h16 = hdr + " " * ((16 - (10 + len(hdr) + 1) % 16) % 16)
    if (10 + len(h16) + 1) % 64 == 0:
        h16 += " " * 16
    s.add("valid.npy_header_aligned_16", "valid",
          net(B1ST, s.file("npy/aligned16.npy", npy_bytes(rgb, header=(h16 + "\n").encode(), pad=False)), SN)[0],
          expect_exit=[0], expect_files=["{scratch}/logits.npy"],
          note="data aligned to 16 bytes, not 64: what numpy < 1.14 wrote")

    # ========================= weights: NaN / Inf ================================================
    nan_b1 = with_value(b1, "pam_1.conv_d.bias", 37, np.nan)
    inf_b1 = with_value(b1, "block1.0.attn.q.weight", 1234, np.inf)  # [19, 18]
    it, bl = st_layout(nan_b1)
    write_safetensors(s.path("ckpt/nan_weight.safetensors"), it, bl)
    it, bl = st_layout(inf_b1)
    write_safetensors(s.path("ckpt/inf_weight.safetensors"), it, bl)
    t, st = torch_layout(nan_b1)
    write_torch_zip(s.path("ckpt/nan_weight_zip.pth"), t, st)
    t, st = torch_layout(inf_b1)
    write_legacy(s.path("ckpt/inf_weight_legacy.pth"), t, st)
    nan_re = [r"pam_1\.conv_d\.bias", index_regex(37, (37,))]
    inf_re = [r"block1\.0\.attn\.q\.weight", index_regex(1234, (19, 18))]
    fail(s, "weights.nan_safetensors_cpu", "weights", net("{cases}/ckpt/nan_weight.safetensors", RGB, SN),
         ["nan_weight.safetensors"], "NaN in pam_1.conv_d.bias[37]: exit 0 today", regex=nan_re)
    fail(s, "weights.inf_safetensors_device", "weights", net("{cases}/ckpt/inf_weight.safetensors", RGB, SN, device=None),
         ["inf_weight.safetensors"], "+Inf in block1.0.attn.q.weight[19, 18] (flat 1234), on the device", regex=inf_re)
    fail(s, "weights.nan_zip_cpu", "weights", net("{cases}/ckpt/nan_weight_zip.pth", RGB, SN), ["nan_weight_zip.pth"],
         "NaN in a torch zip checkpoint", regex=nan_re)
    fail(s, "weights.inf_legacy_cpu", "weights", net("{cases}/ckpt/inf_weight_legacy.pth", RGB, SN),
         ["inf_weight_legacy.pth"], "+Inf in a legacy torch.save checkpoint", regex=inf_re)
    a, _, e = infer_frame(IMG, CAL, depth=DEP)
    fail(s, "weights.nan_infer", "weights", (a[:2] + ["--weights", "{cases}/ckpt/nan_weight.safetensors"] + a[4:], [], e),
         ["nan_weight.safetensors"], "NaN weight through infer: no picture may be written", regex=nan_re)

    # ========================= safetensors =====================================================
    def st_fail(id, note, names=None, regex=(), cmd=convert, **kw):
        p = "{cases}/st/%s.safetensors" % id
        fail(s, "safetensors." + id, "safetensors", cmd(p), [base(p)] if names is None else names, note, regex=regex,
             **kw)

    def st_path(id):
        return s.path("st/%s.safetensors" % id)

    def st_valid(id, note):
        s.add("valid." + id, "valid", convert("{cases}/st/%s.safetensors" % id)[0], expect_exit=[0],
              expect_files=["{scratch}/out.safetensors"], note=note)

    write_safetensors(st_path("header_len_low_byte_0x80"), items, blobs, low_bits=(0x80, 0xFF))
    st_valid("header_len_low_byte_0x80", "a valid b1 file whose header length has 0x80 as its low byte: taken for a "
                                         "legacy torch file today (must load)")
    write_safetensors(st_path("header_len_80_02"), items, blobs, low_bits=(0x0280, 0xFFFF))
    st_valid("header_len_80_02", "a valid file starting with bytes 80 02 (a pickle PROTO 2 look-alike)")
    write_safetensors(st_path("unordered_offsets"), list(reversed(items)), blobs)
    st_valid("unordered_offsets", "valid: header entries in the reverse order of their data (the format allows it)")
    write_safetensors(st_path("no_metadata"), items, blobs, metadata=None)
    st_valid("no_metadata", "valid: no __metadata__")
    # overlapping: the last entry points at the bytes of the one before it (same size), and the
    # file is one blob shorter.
    ov_items = [(n, dict(d)) for n, d in items]
    n_last, d_last = ov_items[-1]
    prev = [i for i, (n, d) in enumerate(ov_items[:-1]) if d["data_offsets"][1] - d["data_offsets"][0] ==
            d_last["data_offsets"][1] - d_last["data_offsets"][0] and d["dtype"] == d_last["dtype"]][-1]
    ov_items[-1] = (n_last, dict(d_last, data_offsets=list(ov_items[prev][1]["data_offsets"])))
    write_safetensors(st_path("overlapping_offsets"), ov_items, blobs[:-1])
    st_fail("overlapping_offsets", "'%s' and '%s' share their bytes (a complete b1 file otherwise): converts today" %
            (ov_items[prev][0], n_last))
    # two big entries half-overlapping
    half = [(n, dict(d)) for n, d in items]
    big = [i for i, (n, d) in enumerate(half) if d["data_offsets"][1] - d["data_offsets"][0] >= 16384]
    i0 = big[0]
    sz = half[i0][1]["data_offsets"][1] - half[i0][1]["data_offsets"][0]
    # shift every later offset back by sz/2 so entry i0+1 starts inside entry i0.
    shift = sz // 2
    for j in range(i0 + 1, len(half)):
        b0, e0 = half[j][1]["data_offsets"]
        half[j] = (half[j][0], dict(half[j][1], data_offsets=[b0 - shift, e0 - shift]))
    write_safetensors(st_path("half_overlapping_offsets"), half, blobs, data_size=half[-1][1]["data_offsets"][1])
    st_fail("half_overlapping_offsets", "every entry after '%s' starts half-way into the previous one" % half[i0][0])
    gap = [(n, dict(d)) for n, d in items]
    b0, e0 = gap[-1][1]["data_offsets"]
    gap[-1] = (gap[-1][0], dict(gap[-1][1], data_offsets=[b0 + 8, e0 + 8]))
    write_safetensors(st_path("gap_in_offsets"), gap, blobs[:-1] + [b"\0" * 8, blobs[-1]])
    st_fail("gap_in_offsets", "8 unused bytes before the last entry (the format forbids holes)")
    write_safetensors(st_path("trailing_bytes"), items, blobs, trailing=b"\0" * 16)
    st_fail("trailing_bytes", "16 bytes after the last entry's data (not covered by any entry)")
    end = items[-1][1]["data_offsets"][1]
    size0 = items[0][1]["data_offsets"][1] - items[0][1]["data_offsets"][0]
    dup_items = items + [(items[0][0], dict(items[0][1], data_offsets=[end, end + size0]))]
    write_safetensors(st_path("duplicate_name"), dup_items, blobs + [np.full(size0 // 4, 2.0, "<f4")])
    st_fail("duplicate_name", "entry '%s' twice in the JSON header" % items[0][0], regex=[r"pam_1\.alpha"])
    extra_e = b1 + [("pam_9.x", np.ones(4, "<f4"))]
    it, bl = st_layout(extra_e)
    write_safetensors(st_path("unknown_entry_pam_9"), it, bl)
    st_fail("unknown_entry_pam_9", "a complete b1 plus an unknown entry 'pam_9.x': passes today", regex=[r"pam_9\.x"])
    extra_e = b1 + [("x.num_batches_tracked", np.array(5, "<i8"))]
    it, bl = st_layout(extra_e)
    write_safetensors(st_path("unknown_entry_nbt"), it, bl)
    st_fail("unknown_entry_nbt", "b1 plus 'x.num_batches_tracked' (no such BatchNorm): passes today",
            regex=[r"x\.num_batches_tracked"])
    it, bl = st_layout([e for e in b1 if e[0] != "cam.fc.bias"])
    write_safetensors(st_path("missing_entry"), it, bl)
    st_fail("missing_entry", "b1 without 'cam.fc.bias'", regex=[r"cam\.fc\.bias"])
    wrong = [(n, a.T.copy() if n == "head.linear_c4.proj.weight" else a) for n, a in b1]
    it, bl = st_layout(wrong)
    write_safetensors(st_path("wrong_shape"), it, bl)
    st_fail("wrong_shape", "head.linear_c4.proj.weight stored as 512x256 instead of 256x512",
            regex=[r"head\.linear_c4\.proj\.weight"])
    f64 = [(n, a.astype("<f8") if n == "cam.fc.bias" else a) for n, a in b1]
    it, bl = st_layout(f64)
    write_safetensors(st_path("f64_entry"), it, bl)
    st_fail("f64_entry", "cam.fc.bias stored as F64", regex=[r"cam\.fc\.bias"])
    f16 = [(n, a.astype("<f2") if n == "cam.fc.bias" else a) for n, a in b1]
    it, bl = st_layout(f16)
    write_safetensors(st_path("f16_entry"), it, bl)
    st_fail("f16_entry", "cam.fc.bias stored as F16", regex=[r"cam\.fc\.bias"])
    write_safetensors(st_path("metadata_not_strings"), items, blobs, metadata='{"format":"pt","epoch":7}')
    st_fail("metadata_not_strings", "__metadata__ with a number value (the format says str -> str)")
    it = [(n, dict(d)) for n, d in items]
    it[3] = (it[3][0], dict(it[3][1], dtype="F33"))
    write_safetensors(st_path("unknown_dtype"), it, blobs)
    st_fail("unknown_dtype", "dtype 'F33'")
    for nm, offs, note in [("offsets_reversed", "[100,50]", "begin > end"),
                           ("offsets_negative", "[-4,0]", "negative begin"),
                           ("offsets_float", "[0.5,4.5]", "fractional offsets"),
                           ("offsets_huge", "[18446744073709551608,18446744073709551612]", "offsets near 2^64"),
                           ("offsets_three", "[0,4,8]", "three offsets")]:
        hdr_t = b'{"a":{"dtype":"F32","shape":[1],"data_offsets":' + offs.encode() + b'}}'
        write_safetensors(st_path(nm), [], [np.zeros(1, "<f4")], header=hdr_t)
        st_fail(nm, note)
    for nm, shape, note in [("shape_negative", "[-1]", "negative dimension"),
                            ("shape_overflow", "[4611686018427387904,4611686018427387904]", "shape (2^62, 2^62)"),
                            ("shape_float", "[1.5]", "fractional dimension"),
                            ("shape_wraps", "[4294967296,4294967296,1]", "numel 2^64 wraps to 0"),
                            ("shape_huge_exponent", "[1e400]", "a number beyond double")]:
        hdr_t = b'{"a":{"dtype":"F32","shape":' + shape.encode() + b',"data_offsets":[0,4]}}'
        write_safetensors(st_path(nm), [], [np.zeros(1, "<f4")], header=hdr_t)
        st_fail(nm, note)
    tiny_hdr = b'{"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}}'
    write_safetensors(st_path("header_len_beyond_file"), [], [np.zeros(1, "<f4")], header=tiny_hdr, len_field=4096)
    st_fail("header_len_beyond_file", "header length 4096 in a 72-byte file")
    write_safetensors(st_path("header_len_max"), [], [np.zeros(1, "<f4")], header=tiny_hdr, len_field=2**64 - 1)
    st_fail("header_len_max", "header length 2^64-1")
    write_safetensors(st_path("header_len_zero"), [], [np.zeros(1, "<f4")], header=b"", len_field=0)
    st_fail("header_len_zero", "header length 0")
    st_path("short_file").write_bytes(b"\x10\0\0")
    st_fail("short_file", "3 bytes")
    st_path("empty_file").write_bytes(b"")
    st_fail("empty_file", "0 bytes")
    write_safetensors(st_path("bad_json"), [], [], header=b'{"a":{"dtype":"F32",')
    st_fail("bad_json", "JSON cut off")
    write_safetensors(st_path("json_array"), [], [], header=b"[1,2,3]")
    st_fail("json_array", "the header is a JSON array")
    write_safetensors(st_path("json_nan_literal"), [], [np.zeros(1, "<f4")],
                      header=b'{"a":{"dtype":"F32","shape":[NaN],"data_offsets":[0,4]}}')
    st_fail("json_nan_literal", "a NaN literal in the JSON")
    write_safetensors(st_path("json_bad_utf8"), items, blobs, metadata=b'{"format":"pt","\xff\xfe":"x"}')
    st_fail("json_bad_utf8", "a complete b1 whose __metadata__ has a key of invalid UTF-8 (JSON must be UTF-8)")
    write_safetensors(st_path("json_deep_nesting"), [], [], header=b"[" * 1000000 + b"]" * 1000000)
    st_fail("json_deep_nesting", "1,000,000 nested JSON arrays (a recursive parser overflows its stack)")
    write_safetensors(st_path("json_deep_objects"), [], [], header=b'{"a":' * 500000 + b"1" + b"}" * 500000)
    st_fail("json_deep_objects", "500,000 nested JSON objects")
    n_vals = 10 * 1024 * 1024  # "0," * 10M = 20 MB of header
    write_safetensors(st_path("huge_header_20mb"), [], [],
                      header=b'{"__metadata__":{"format":"pt"},"a":{"dtype":"F32","shape":[' + b"0," * (n_vals - 1) +
                             b'0],"data_offsets":[0,0]}}')
    # 244 MB measured (2026-12-24; it peaked at 556 MB before the 2^20-value bound).
    st_fail("huge_header_20mb", "a 20 MB header of 10M numbers: 1.8 GB of JSON values once", rss_cap_mb=320)
    write_safetensors(st_path("huge_metadata_valid"), items, blobs,
                      metadata="{" + ",".join('"k%d":""' % i for i in range(1500000)) + "}")
    s.add("memory.huge_metadata_valid", "memory", convert("{cases}/st/huge_metadata_valid.safetensors")[0],
          expect_exit=[0], expect_files=["{scratch}/out.safetensors"], rss_cap_mb=384,
          note="a valid b1 file with 1.5M metadata strings (15 MB of header, under the format's 100 MB): must load "
               "within 384 MB (261 MB measured 2026-12-24: the strings are checked, not kept)")

    # ========================= torch zip checkpoints =============================================
    def zip_fail(id, note, names=None, regex=(), cmd=convert, cls="torch_zip", **kw):
        p = "{cases}/zip/%s.pth" % id
        fail(s, cls + "." + ("" if cls == "torch_zip" else "zip_") + id, cls, cmd(p), [base(p)] if names is None else names, note, regex=regex, **kw)

    def zpath(id):
        return s.path("zip/%s.pth" % id)

    one = [("w", np.arange(4, dtype="<f4"))]
    t1, st1 = torch_layout(one)

    def tz(id, tensors=None, storages=None, pkl=None, **kw):
        write_torch_zip(zpath(id), tensors if tensors is not None else t1, st1 if storages is None else storages,
                        pkl=pkl, **kw)

    # semantic: complete b1 otherwise
    t, st = torch_layout(b1 + [("pam_9.x", np.ones(4, "<f4"))])
    write_torch_zip(zpath("unknown_entry_pam_9"), t, st)
    zip_fail("unknown_entry_pam_9", "b1 plus 'pam_9.x': passes today", regex=[r"pam_9\.x"])
    t, st = torch_layout(b1 + [("x.num_batches_tracked", np.array(3, "<i8"))])
    write_torch_zip(zpath("unknown_entry_nbt"), t, st)
    zip_fail("unknown_entry_nbt", "b1 plus 'x.num_batches_tracked': passes today", regex=[r"x\.num_batches_tracked"])
    t, st = torch_layout(b1)
    dup_t = t + [(t[0][0], dict(t[1][1]))]  # 'pam_1.alpha' again, pointing at another storage
    write_torch_zip(zpath("duplicate_dict_key"), dup_t, st)
    zip_fail("duplicate_dict_key", "the state_dict pickle sets 'pam_1.alpha' twice (different tensors)",
             regex=[r"pam_1\.alpha"])
    write_torch_zip(zpath("duplicate_zip_entry"), t, st, extra_entries=[("archive/data/5", np.full(
        st["5"].size, 7, "<f4"))])
    zip_fail("duplicate_zip_entry", "two zip entries named 'archive/data/5' with different bytes")
    write_torch_zip(zpath("duplicate_data_pkl"), t, st, extra_entries=[("archive/data.pkl", p_state_dict(t[:3]))])
    zip_fail("duplicate_data_pkl", "two 'archive/data.pkl' entries (which one is the checkpoint?)")
    t_int = [(n, dict(d, type="DoubleStorage")) if n == "cam.fc.bias" else (n, d) for n, d in t]
    st_int = dict(st)
    k = dict(t)["cam.fc.bias"]["key"]
    st_int[k] = st[k].astype("<f8")
    write_torch_zip(zpath("wrong_dtype_double"), t_int, st_int)
    zip_fail("wrong_dtype_double", "cam.fc.bias as a DoubleStorage", regex=[r"cam\.fc\.bias"])
    write_torch_zip(zpath("missing_storage"), t, st, skip_keys=(k,))
    zip_fail("missing_storage", "the zip entry of cam.fc.bias's storage is missing", regex=[r"cam\.fc\.bias|data/%s" % k])

    # views and sizes
    N = 16384
    tz("stride0_view_1gb", tensors=[("w", dict(type="FloatStorage", key="0", numel=1, offset=0, size=[N, N],
                                               stride=[0, 0]))], storages={"0": np.ones(1, "<f4")})
    zip_fail("stride0_view_1gb", "a 16384x16384 stride-0 view of a 1-element storage: ~650 bytes make 1 GB today",
             cls="memory")
    tz("self_overlapping_view", tensors=[("w", dict(type="FloatStorage", key="0", numel=2 * N, offset=0, size=[N, N],
                                                    stride=[1, 1]))], storages={"0": np.ones(2 * N, "<f4")})
    zip_fail("self_overlapping_view", "a 16384x16384 view with strides (1, 1) over 32768 floats (128 kB -> 1 GB)",
             cls="memory")
    tied = [("w%d" % i, dict(type="FloatStorage", key="0", numel=1, offset=0, size=[4096, 4096], stride=[0, 0]))
            for i in range(16)]
    tz("tied_storage_flood", tensors=tied, storages={"0": np.ones(1, "<f4")})
    zip_fail("tied_storage_flood", "16 entries, each a 4096x4096 stride-0 view (64 MB, under a per-view limit) of the "
                                   "same 1-float storage: 2.7 kB make 1.1 GB", cls="memory")
    tz("view_out_of_bounds", tensors=[("w", dict(type="FloatStorage", key="0", numel=4, offset=2, size=[4],
                                                 stride=[1]))])
    zip_fail("view_out_of_bounds", "offset 2 + 4 elements in a 4-element storage")
    tz("view_huge_stride", tensors=[("w", dict(type="FloatStorage", key="0", numel=4, offset=0, size=[2],
                                               stride=[2**62]))])
    zip_fail("view_huge_stride", "stride 2^62 (offset arithmetic overflows)")
    tz("size_huge", tensors=[("w", dict(type="FloatStorage", key="0", numel=4, offset=0, size=[2**40], stride=[1]))])
    zip_fail("size_huge", "a tensor of 2^40 elements over a 4-element storage")
    tz("numel_huge", tensors=[("w", dict(type="FloatStorage", key="0", numel=2**62, offset=0, size=[4], stride=[1]))])
    zip_fail("numel_huge", "the storage declares 2^62 elements (its zip entry has 16 bytes)")
    tz("negative_offset", tensors=[("w", dict(type="FloatStorage", key="0", numel=4, offset=-1, size=[4],
                                              stride=[1]))])
    zip_fail("negative_offset", "storage offset -1")
    tz("rank_mismatch", tensors=[("w", dict(type="FloatStorage", key="0", numel=4, offset=0, size=[2, 2],
                                            stride=[1]))])
    zip_fail("rank_mismatch", "size of rank 2, stride of rank 1")
    tz("two_dtypes_one_storage", tensors=[("w", t1[0][1]), ("v", dict(t1[0][1], type="LongStorage"))])
    zip_fail("two_dtypes_one_storage", "one storage used as float32 and as int64")
    tz("storage_short", storages={"0": np.arange(2, dtype="<f4")})
    zip_fail("storage_short", "the storage entry holds 8 bytes, the tensor needs 16")

    # zip structure
    deflated = {"0": dict(method=8, usize=0xF0000000, central_usize=0xF0000000)}
    tz("declared_size_3_75gib", storage_opts=deflated)
    zip_fail("declared_size_3_75gib", "a deflated storage entry whose headers claim 3.75 GiB (16 bytes inflate): "
                                      "allocated before inflating today", cls="memory")
    # the pickle entry deflated and lying about its size
    z = ZipWriter(zpath("data_pkl_declared_3_75gib"))
    z.add("archive/data.pkl", p_state_dict(t1), method=8, usize=0xF0000000, central_usize=0xF0000000)
    z.add("archive/data/0", st1["0"])
    z.close()
    zip_fail("data_pkl_declared_3_75gib", "data.pkl deflated, headers claim 3.75 GiB", cls="memory")
    tz("declared_size_small", storage_opts={"0": dict(method=8, usize=8, central_usize=8)})
    zip_fail("declared_size_small", "a deflated entry that inflates to 16 bytes but claims 8")
    tz("bad_crc", storage_opts={"0": dict(crc=0x12345678, central_crc=0x12345678)})
    zip_fail("bad_crc", "the storage entry's CRC is wrong")
    tz("local_central_mismatch", storage_opts={"0": dict(central_usize=12, central_csize=12)})
    zip_fail("local_central_mismatch", "local header says 16 bytes, central directory 12")
    tz("good_small")
    raw = zpath("good_small").read_bytes()
    zpath("truncated_half").write_bytes(raw[:len(raw) // 2])
    zip_fail("truncated_half", "the zip cut in half")
    zpath("truncated_eocd").write_bytes(raw[:-5])
    zip_fail("truncated_eocd", "the end-of-central-directory record cut")
    zpath("pk_garbage").write_bytes(b"PK\x03\x04" + b"\x00" * 200)
    zip_fail("pk_garbage", "PK\\x03\\x04 then zeros")
    zpath("empty_file").write_bytes(b"")
    zip_fail("empty_file", "0-byte .pth", regex=[r"(?i)empty"])
    z = ZipWriter(zpath("cd_offset_huge"))
    z.add("archive/data.pkl", p_state_dict(t1))
    z.add("archive/data/0", st1["0"])
    z.close(cd_offset_delta=0x7FFFFF00)
    zip_fail("cd_offset_huge", "central directory offset past the end")
    z = ZipWriter(zpath("entry_count_65535"))
    z.add("archive/data.pkl", p_state_dict(t1))
    z.add("archive/data/0", st1["0"])
    z.close(entry_count=65535)
    zip_fail("entry_count_65535", "the end record claims 65535 entries (2 present)")
    z = ZipWriter(zpath("no_data_pkl"))
    z.add("archive/data/0", st1["0"])
    z.close()
    zip_fail("no_data_pkl", "no archive/data.pkl")
    tz("byteorder_middle", byteorder=b"middle")
    zip_fail("byteorder_middle", "archive/byteorder is 'middle'")
    tz("storage_key_traversal", tensors=[("w", dict(t1[0][1], key="../../../etc/passwd"))])
    zip_fail("storage_key_traversal", "storage key '../../../etc/passwd'")

    # pickles (inside a valid zip, command convert)
    def pk(id, data, note, cls="torch_zip", regex=(), **kw):
        tiny_zip(zpath(id), data, {"0": st1["0"]})
        zip_fail(id, note, cls=cls, regex=regex, **kw)

    P = b"\x80\x02"
    pk("pickle_not_a_dict", P + b"]K\x01a.", "the pickle is a list")
    pk("pickle_forbidden_global", P + b"cos\nsystem\nX\x04\x00\x00\x00echo\x85R.", "os.system via GLOBAL + REDUCE",
       regex=[r"(?i)forbidden|not allowed|refus"])
    pk("pickle_no_stop", p_state_dict(t1)[:-1], "no STOP opcode")
    pk("pickle_truncated", p_state_dict(t1)[:30], "cut inside a GLOBAL")
    pk("pickle_unknown_opcode", P + b"\xff.", "opcode 0xff")
    pk("pickle_next_buffer", b"\x80\x05\x97.", "protocol 5 NEXT_BUFFER (out-of-band data)")
    pk("pickle_binunicode8_2_63", P + b"\x8d" + struct.pack("<Q", 2**63) + b"abc.", "BINUNICODE8 of length 2^63")
    pk("pickle_binbytes_4g", P + b"B\xff\xff\xff\xff" + b"abc.", "BINBYTES of length 2^32-1 in a short file")
    pk("pickle_long4_2g", P + b"\x8b\xff\xff\xff\x7f" + b"\x01" * 16 + b".", "LONG4 claiming 2 GiB of digits")
    pk("pickle_setitems_odd", P + b"}(X\x01\x00\x00\x00aK\x01X\x01\x00\x00\x00bu.", "SETITEMS with 3 values")
    pk("pickle_append_to_tuple", P + b")K\x01a.", "APPEND to a tuple")
    pk("pickle_build_on_string", P + b"X\x01\x00\x00\x00a}b.", "BUILD on a str")
    pk("pickle_get_unset_memo", P + b"h\x07.", "BINGET of an unset memo slot")
    pk("pickle_text_put_huge", P + b"]p99999999999999999999999\n.", "PUT with a 23-digit index")
    pk("pickle_stack_underflow", P + b"0.", "POP on an empty stack")
    pk("pickle_empty_stop", P + b".", "STOP with an empty stack")
    pk("pickle_reduce_non_tuple", P + b"ccollections\nOrderedDict\nK\x01R.", "REDUCE with an int as arguments")
    pk("pickle_pid_wrong_arity", P + b"}X\x01\x00\x00\x00w" + p_global("torch._utils", "_rebuild_tensor_v2") +
       b"(X\x07\x00\x00\x00storage\x85QK\x00)))\x89ccollections\nOrderedDict\n)RtRs.", "persistent id of 1 item")
    pk("pickle_size_not_int", p_state_dict([("w", t1[0][1])]).replace(b"K\x04\x85K\x01\x85",
                                                                      b"G" + struct.pack(">d", 4.0) + b"\x85K\x01\x85"),
       "tensor size (4.0,) as a float")
    # pickle bombs: small files, huge object graphs or deep recursion
    bomb = "pickle_bomb"
    pk("empty_tuple_flood_1mb", P + b")" * (1 << 20) + b".", "1 MB of ')' (EMPTY_TUPLE): 5.4 GB today", cls=bomb)
    pk("empty_tuple_flood_8mb", P + b")" * (8 << 20) + b".",
       "8 MB of ')': must stay under 50 x 8 MB (one Value per 2 bytes of ~200 bytes each is 100x)", cls=bomb)
    pk("empty_tuple_flood_no_stop", P + b")" * (1 << 20), "1 MB of ')' and no STOP", cls=bomb)
    pk("mark_flood_1mb", P + b"(" * (1 << 20) + b".", "1 MB of '(' (MARK)", cls=bomb)
    pk("empty_list_flood_1mb", P + b"]" * (1 << 20) + b".", "1 MB of ']' (EMPTY_LIST)", cls=bomb)
    pk("empty_dict_flood_1mb", P + b"}" * (1 << 20) + b".", "1 MB of '}' (EMPTY_DICT)", cls=bomb)
    pk("none_flood_1mb", P + b"N" * (1 << 20) + b".", "1 MB of 'N' (NONE)", cls=bomb)
    pk("mark_tuple_flood", P + b"(t" * (1 << 19) + b".", "512k '(t' pairs: an empty tuple per 2 bytes", cls=bomb)
    pk("dup_flood", P + b"]" + b"2" * (1 << 20) + b".", "a list DUPed 1M times", cls=bomb)
    pk("memoize_flood", b"\x80\x04]" + b"\x94" * (1 << 20) + b".", "1M MEMOIZE of one list", cls=bomb)
    pk("memo_huge_index", P + b"]r\xff\xff\xff\xff.", "LONG_BINPUT at index 2^32-1 (a vector memo would resize to it)",
       cls=bomb)
    pk("memo_many_puts", P + b"]" + b"".join(b"r" + struct.pack("<I", i * 4099) for i in range(200000)) + b".",
       "200k LONG_BINPUT at scattered indices", cls=bomb)
    laughs = P + b"}X\x01\x00\x00\x00x" + b"]q\x00X\x03\x00\x00\x00lola0"
    for i in range(1, 40):
        laughs += b"(" + (b"h" + bytes([i - 1])) * 10 + b"lq" + bytes([i]) + b"0"
    laughs += b"h" + bytes([39]) + b"s."
    pk("billion_laughs", laughs, "40 levels of 10 memo references each: 10^39 leaves in 900 bytes (any tree walk hangs)",
       cls=bomb)
    dag = P + b"}X\x01\x00\x00\x00x]" + b"2\x86" * 100000 + b"s."
    pk("dag_bomb", dag, "(t, t) nested 100k times by DUP + TUPLE2: 2^100000 paths in 200 kB", cls=bomb)
    deep = 1000000
    pk("deep_lists_1m", P + b"}X\x01\x00\x00\x00x" + b"]" * deep + b"a" * (deep - 1) + b"s.",
       "1,000,000 nested lists (a recursive walk overflows the stack)", cls=bomb)
    pk("deep_lists_4m", P + b"}X\x01\x00\x00\x00x" + b"]" * (4 * deep) + b"a" * (4 * deep - 1) + b"s.",
       "4,000,000 nested lists in 8 MB (must stay under 50 x 8 MB)", cls=bomb)
    pk("deep_tuples_1m", P + b"}X\x01\x00\x00\x00x)" + b"\x85" * deep + b"s.", "1,000,000 nested 1-tuples", cls=bomb)
    pk("deep_dicts", P + b"}X\x01\x00\x00\x00x" + b"}X\x01\x00\x00\x00k" * 300000 + b"N" + b"s" * 300000 + b"s.",
       "300,000 nested dicts", cls=bomb)
    pk("cyclic_state_dict", P + b"}q\x00X\x01\x00\x00\x00xh\x00s.", "a dict containing itself", cls=bomb)
    pk("long_strings", P + b"]" + (b"X" + struct.pack("<I", 1 << 20) + b"a" * (1 << 20) + b"a") * 3 + b".",
       "a few 1 MB strings (must stay proportional to the file)", cls=bomb)

    # ========================= legacy torch.save ===============================================
    def leg_fail(id, note, names=None, regex=(), cls="torch_legacy", **kw):
        p = "{cases}/legacy/%s.pth" % id
        fail(s, cls + "." + ("" if cls == "torch_legacy" else "legacy_") + id, cls, convert(p), [base(p)] if names is None else names, note, regex=regex, **kw)

    def lpath(id):
        return s.path("legacy/%s.pth" % id)

    t, st = torch_layout(b1 + [("pam_9.x", np.ones(4, "<f4"))])
    write_legacy(lpath("unknown_entry_pam_9"), t, st)
    leg_fail("unknown_entry_pam_9", "b1 plus 'pam_9.x'", regex=[r"pam_9\.x"])
    t, st = torch_layout(b1)
    write_legacy(lpath("duplicate_dict_key"), t + [(t[0][0], dict(t[1][1]))], st)
    leg_fail("duplicate_dict_key", "'pam_1.alpha' set twice", regex=[r"pam_1\.alpha"])
    write_legacy(lpath("stride0_view_1gb"), [("w", dict(type="FloatStorage", key="0", numel=1, offset=0, size=[N, N],
                                                        stride=[0, 0]))], {"0": np.ones(1, "<f4")})
    leg_fail("stride0_view_1gb", "a stride-0 16384x16384 view of one float", cls="memory")
    write_legacy(lpath("tied_storage_flood"), tied, {"0": np.ones(1, "<f4")})
    leg_fail("tied_storage_flood", "16 stride-0 4096x4096 views of one float (legacy format): 1.1 GB", cls="memory")
    write_legacy(lpath("count_huge"), t1, st1, counts={"0": 2**62})
    leg_fail("count_huge", "the data section's element count is 2^62")
    write_legacy(lpath("count_negative"), t1, st1, counts={"0": -1})
    leg_fail("count_negative", "element count -1")
    write_legacy(lpath("protocol_1000"), t1, st1, version=b"\x80\x02M\xe8\x03.")
    leg_fail("protocol_1000", "protocol version 1000")
    write_legacy(lpath("sys_info_list"), t1, st1, sys_info=[1, 2])
    leg_fail("sys_info_list", "sys_info is a list")
    write_legacy(lpath("trailing_garbage"), t1, st1, trailing=b"garbage!")
    leg_fail("trailing_garbage", "8 bytes after the last storage")
    write_legacy(lpath("tuple_flood"), obj=P + b")" * (1 << 20) + b".", keys=[], storages={})
    leg_fail("tuple_flood", "1 MB of ')' as the object pickle", cls="pickle_bomb")
    write_legacy(lpath("deep_lists"), obj=P + b"}X\x01\x00\x00\x00x" + b"]" * deep + b"a" * (deep - 1) + b"s.",
                 keys=[], storages={})
    leg_fail("deep_lists", "1,000,000 nested lists as the object pickle", cls="pickle_bomb")
    lpath("magic_only").write_bytes(LEGACY_MAGIC)
    leg_fail("magic_only", "the magic number pickle and nothing else")
    write_legacy(lpath("cut_in_storages"), t, st)
    os.truncate(lpath("cut_in_storages"), lpath("cut_in_storages").stat().st_size - 1000)
    leg_fail("cut_in_storages", "b1 legacy file missing its last 1000 bytes")
    for fx, note, rx in [("legacy_missing_key.pth", "a storage of the pickle missing from the key list", ()),
                         ("legacy_big_endian.pth", "sys_info says big-endian", ()),
                         ("legacy_evil_global.pth", "os.system as the object pickle", ()),
                         ("evil_stack_global.pth", "builtins.eval via STACK_GLOBAL (zip)", ()),
                         ("deep.pth", "20000 nested lists (zip)", ()),
                         ("cyclic.pth", "a list that contains itself (zip)", ()),
                         ("whole_module.pth", "a pickled nn.Module", ())]:
        s.add("fixture." + fx[:-4], "torch_fixture", convert(FIXTURES + "/" + fx)[0], expect_exit=[1],
              stderr_has=[fx], absent=["{scratch}/out.safetensors"], note=note + " (tests/fixtures/checkpoint)")

    # ========================= real torch.save output (needs torch) ============================
    torch_skip = None
    if use_torch:
        try:
            import torch
            torch.save({"w": torch.zeros(1).expand(N, N)}, str(s.path("torch/stride0_expand.pth")))
            torch.save({"w": torch.zeros(1).expand(N, N)}, str(s.path("torch/stride0_expand_legacy.pth")),
                       _use_new_zipfile_serialization=False)
        except Exception as e:  # torch missing or broken
            torch_skip = "torch not available (%s)" % type(e).__name__
    else:
        torch_skip = "torch not used (--no-torch)"
    for nm, note in [("stride0_expand", "torch.save of torch.zeros(1).expand(16384, 16384): the issue's 652 bytes -> 1 GB"),
                     ("stride0_expand_legacy", "the same, legacy format")]:
        p = "{cases}/torch/%s.pth" % nm
        s.add("memory.torch_" + nm, "memory", convert(p)[0], expect_exit=[1], stderr_has=[nm + ".pth"],
              absent=["{scratch}/out.safetensors"], note=note, needs=["torch"], skip=torch_skip)

    # ========================= calibration ===================================================
    K, R, T = fr["K"], fr["R"], fr["T"]
    good_orfd = orfd_calib_text(K, R, T)

    def cal_fail(id, text, note, regex=(), fmt="orfd", cmd="depth", names=None):
        p = s.file("calib/%s.txt" % id, text)
        c = depth_cmd(LID if fmt == "orfd" else KLID, p, fmt) if cmd == "depth" else \
            normals_cmd(DEP if fmt == "orfd" else KDEP, p, fmt)
        fail(s, "calib.%s" % id, "calib", c, [base(p)] if names is None else names, note, regex=regex)

    lines = good_orfd.splitlines()
    for i, key in enumerate(["cam_K", "cam_RT", "lidar_R", "lidar_T"]):
        cal_fail("orfd_missing_" + key, "\n".join(l for j, l in enumerate(lines) if j != i) + "\n",
                 "no '%s' line" % key, regex=[key])
    cal_fail("orfd_duplicate_cam_K", good_orfd + "cam_K: 800 0 80 0 800 48 0 0 1\n",
             "cam_K twice with different values (the first is taken silently today)", regex=["cam_K"])
    cal_fail("orfd_duplicate_lidar_T", good_orfd + "lidar_T: 0 5 0\n", "lidar_T twice", regex=["lidar_T"])
    cal_fail("orfd_non_numeric", good_orfd.replace("cam_K: ", "cam_K: abc ", 1), "cam_K has 'abc'", regex=["cam_K"])
    cal_fail("orfd_nan", lines[0] + "\n" + lines[1].replace(lines[1].split()[1], "nan", 1) + "\n" +
             "\n".join(lines[2:]) + "\n", "cam_RT has 'nan'", regex=["cam_RT"])
    cal_fail("orfd_inf", good_orfd.replace("lidar_T: 0 0 0", "lidar_T: 0 inf 0"), "lidar_T has 'inf'",
             regex=["lidar_T"])
    cal_fail("orfd_overflow", good_orfd.replace("lidar_T: 0 0 0", "lidar_T: 0 1e999 0"), "lidar_T has 1e999",
             regex=["lidar_T"])
    cal_fail("orfd_8_floats", good_orfd.replace(lines[0], " ".join(lines[0].split()[:-1])), "cam_K has 8 floats",
             regex=["cam_K"])
    cal_fail("orfd_10_floats", good_orfd.replace(lines[0], lines[0] + " 1"), "cam_K has 10 floats", regex=["cam_K"])
    cal_fail("orfd_fx_zero", orfd_calib_text(K, R, T, cam_k="0 0 80 0 200 48 0 0 1"), "fx = 0", regex=["cam_K|fx"])
    cal_fail("orfd_fx_negative", orfd_calib_text(K, R, T, cam_k="-200 0 80 0 200 48 0 0 1"), "fx < 0",
             regex=["cam_K|fx"])
    cal_fail("orfd_comma_separated", good_orfd.replace(lines[0], lines[0].replace(" ", ",").replace("cam_K:,", "cam_K: ")),
             "cam_K values separated by commas", regex=["cam_K"])
    cal_fail("orfd_empty", "", "empty calib file")
    cal_fail("orfd_binary", bytes(range(256)) * 4, "binary garbage")
    cal_fail("orfd_normals_dup_cam_K", good_orfd + "cam_K: 800 0 80 0 800 48 0 0 1\n", "duplicate cam_K, via normals",
             regex=["cam_K"], cmd="normals")
    cal_fail("orfd_normals_nan_K", orfd_calib_text(K, R, T, cam_k="nan 0 80 0 200 48 0 0 1"), "cam_K fx = nan (normals)",
             regex=["cam_K"], cmd="normals")
    s.path("calib/a_directory.txt").mkdir(exist_ok=True)
    fail(s, "calib.directory", "calib", depth_cmd(LID, "{cases}/calib/a_directory.txt"), ["a_directory.txt"],
         "a directory given as --calib", regex=[r"(?i)is a directory"])
    fail(s, "calib.missing", "calib", depth_cmd(LID, "{cases}/calib/no_such.txt"), ["no_such.txt"], "missing file")
    good_kitti = kitti_calib_text(K)
    klines = good_kitti.splitlines()
    for i, key in enumerate(["P2", "R0_rect", "Tr_velo_to_cam"]):
        cal_fail("kitti_missing_" + key, "\n".join(l for j, l in enumerate(klines) if j != i) + "\n",
                 "no '%s' line" % key, regex=[key], fmt="kitti")
    cal_fail("kitti_duplicate_P2", good_kitti + "P2: " + " ".join(["1"] * 12) + "\n", "P2 twice", regex=["P2"],
             fmt="kitti")
    cal_fail("kitti_nan_Tr", kitti_calib_text(K, tr="nan 0 0 0 0 1 0 0 0 0 1 0"), "Tr_velo_to_cam has nan",
             regex=["Tr_velo_to_cam"], fmt="kitti")
    cal_fail("kitti_short_R0", kitti_calib_text(K, r0="1 0 0 0 1 0 0 0"), "R0_rect has 8 floats", regex=["R0_rect"],
             fmt="kitti")
    # A scaled, projective or mirrored "rigid transform": every LiDAR point would land wrongly.
    cal_fail("orfd_scaled_lidar_R", good_orfd.replace("lidar_R: 1 0 0 0 1 0 0 0 1", "lidar_R: 1000 0 0 0 1000 0 0 0 1000"),
             "lidar_R = 1000 I", regex=["lidar_R", "not orthonormal"])
    cal_fail("orfd_scaled_cam_RT", orfd_calib_text(K, 1000 * R, T), "cam_RT's rotation scaled by 1000",
             regex=["cam_RT", "not orthonormal"])
    rt_line = next(l for l in lines if l.startswith("cam_RT:"))
    cal_fail("orfd_projective_cam_RT", good_orfd.replace(rt_line, rt_line.rsplit(" ", 4)[0] + " 0 0 0.5 1"),
             "cam_RT's last row 0 0 0.5 1", regex=["cam_RT", "last row"])
    cal_fail("kitti_scaled_R0", kitti_calib_text(K, r0="1000 0 0 0 1000 0 0 0 1000"), "R0_rect = 1000 I",
             regex=["R0_rect", "not orthonormal"], fmt="kitti")
    cal_fail("kitti_mirror_Tr", kitti_calib_text(K, tr="0 -1 0 0 0 0 -1 0 -1 0 0 0"), "Tr_velo_to_cam a mirror",
             regex=["Tr_velo_to_cam", "determinant"], fmt="kitti")
    cal_fail("kitti_normals_dup_P2", good_kitti + "P2: " + " ".join(["1"] * 12) + "\n", "P2 twice (normals)",
             regex=["P2"], fmt="kitti", cmd="normals")
    crlf = s.file("calib/orfd_crlf.txt", good_orfd.replace("\n", "\r\n"))
    s.add("valid.calib_crlf", "valid", depth_cmd(LID, crlf)[0], expect_exit=[0],
          expect_files=["{scratch}/dense.png"], note="CRLF line endings are a valid calib file")

    # ========================= LiDAR =========================================================
    def lid_fail(id, data, note, regex=(), fmt="orfd"):
        p = s.file("lidar/%s.bin" % id, data)
        fail(s, "lidar." + id, "lidar", depth_cmd(p, CAL if fmt == "orfd" else KCAL, fmt), [base(p)], note,
             regex=regex)

    lid_fail("truncated", fr["lidar"].tobytes()[:-6], "the last record cut (size not a multiple of 20)")
    lid_fail("empty", b"", "0 bytes")
    lid_fail("nan_only", np.full((100, 5), np.nan, "<f4").tobytes(), "100 points, all NaN")
    lid_fail("inf_only", np.full((100, 5), np.inf, "<f4").tobytes(), "100 points, all Inf")
    lid_fail("kitti_truncated", fr["kitti_lidar"].tobytes()[:-3], "KITTI scan cut (not a multiple of 16)", fmt="kitti")
    s.path("lidar/a_directory.bin").mkdir(exist_ok=True)
    fail(s, "lidar.directory", "lidar", depth_cmd("{cases}/lidar/a_directory.bin", CAL), ["a_directory.bin"],
         "a directory as the scan: 'size 9223372036854775807 bytes' today", regex=[r"(?i)is a directory"])
    fail(s, "lidar.missing", "lidar", depth_cmd("{cases}/lidar/no_such.bin", CAL), ["no_such.bin"], "missing scan")
    a, ab, e = infer_frame(IMG, CAL, lidar="{cases}/lidar/nan_only.bin")
    fail(s, "lidar.nan_only_infer", "lidar", (a, ab, e), ["nan_only.bin"], "all-NaN scan through infer")
    fail(s, "lidar.dev_zero", "lidar", depth_cmd("/dev/zero", CAL), ["/dev/zero"],
         "a character device as the scan (endless zeros)", timeout=60)

    # ========================= images =======================================================
    def img_fail(id, data, note, which="image", regex=()):
        p = s.file("image/%s.png" % id, data) if data is not None else "{cases}/image/%s.png" % id
        kw = dict(depth=DEP)
        img = IMG
        if which == "image":
            img = p
        else:
            kw["depth"] = p
        fail(s, "image." + id, "image", infer_frame(img, CAL, **kw), [base(p)], note, regex=regex)

    good_png = png_bytes(fr["image"])
    img_fail("missing", None, "missing image")
    img_fail("empty", b"", "0-byte image")
    img_fail("truncated", good_png[:len(good_png) // 2], "PNG cut in half")
    img_fail("text", b"not an image\n", "a text file named .png")
    img_fail("bad_crc", good_png[:30] + bytes([good_png[30] ^ 1]) + good_png[31:], "IHDR CRC broken")
    img_fail("wrong_size", png_bytes(np.zeros((64, 128, 3), np.uint8)), "image 128x64, depth 160x96")
    img_fail("gray", png_bytes(fr["image"][..., 0]), "1-channel image")
    img_fail("rgb16", png_bytes(fr["image"].astype(np.uint16) * 257, 16), "16-bit RGB image")
    img_fail("depth_wrong_size", png_bytes(np.zeros((64, 128), np.uint16), 16), "depth 128x64, image 160x96",
             which="depth")
    img_fail("depth_8bit", png_bytes(fr["depth"].astype(np.uint8)), "8-bit depth PNG", which="depth")
    img_fail("depth_rgb", png_bytes(np.stack([fr["depth"]] * 3, -1), 16), "3-channel depth PNG", which="depth")
    img_fail("depth_truncated", png_bytes(fr["depth"], 16)[:200], "depth PNG cut", which="depth")
    png_bomb(s.path("image/bomb_16384.png"), 16384, 16384)
    img_fail("bomb_16384", None, "a valid 16384x16384 RGB PNG of ~800 kB (805 MB decoded; depth is 160x96): "
                                 "must be refused from its header")
    s.path("image/directory.png").mkdir(exist_ok=True)
    img_fail("directory", None, "a directory as --image", regex=[r"(?i)is a directory"])
    # sparse depth of a sparse-depth model without --lidar is not covered: no small FuseNet.

    # ========================= eval datasets ===============================================
    def ds_case(id, note, regex=(), strict=True, names=None, **frame_kw):
        root = s.out / ("ds/" + id)
        write_sequence(root, fr, stamps[:1], **frame_kw)
        argv, ab, em = eval_data("{cases}/ds/" + id, ["--strict"] if strict else [])
        nm = names if names is not None else []
        s.add("eval." + id + ("" if strict else "_nostrict"), "eval", argv, expect_exit=[1], stderr_has=nm,
              stderr_regex=list(regex), absent=ab, empty=em, note=note)

    ds_case("label_50x30", "gt_image 50x30 for a 160x96 frame: scored under --strict today",
            regex=[r"1000000000001_fillcolor\.png"], gt=np.full((30, 50, 3), 255, np.uint8))
    ds_case("label_50x30", "the same without --strict: the frame is skipped, nothing scored -> exit 1",
            regex=[r"1000000000001_fillcolor\.png"], strict=False, gt=np.full((30, 50, 3), 255, np.uint8))
    ds_case("label_320x192", "gt_image twice the frame size", regex=[r"_fillcolor\.png"],
            gt=np.full((192, 320, 3), 255, np.uint8))
    ds_case("label_16bit", "16-bit gt_image", regex=[r"_fillcolor\.png"],
            gt=(np.full((H, W, 3), 255, np.uint16) * 257))
    ds_case("depth_size_mismatch", "dense depth 128x64 for a 160x96 image", regex=[r"dense_depth"],
            depth=np.zeros((64, 128), np.uint16))
    root = s.out / "ds/label_50x30_protocol_full"
    write_sequence(root, fr, stamps[:1], gt=np.full((30, 50, 3), 255, np.uint8))
    argv, ab, em = eval_data("{cases}/ds/label_50x30_protocol_full", ["--strict", "--protocol", "full"])
    s.add("eval.label_50x30_protocol_full", "eval", argv, expect_exit=[1], stderr_regex=[r"_fillcolor\.png"],
          absent=ab, empty=em, note="mismatched label under --protocol full")
    fail(s, "eval.data_missing", "eval", eval_data("{cases}/ds/no_such_root"), ["no_such_root"], "no such folder")
    fail(s, "eval.data_is_file", "eval", eval_data(CAL), ["calib.txt"], "--data is a file: must say so",
         regex=[r"(?i)not a (folder|directory)|is a (regular )?file"])

    # ========================= CLI flags ===================================================
    def flag(id, argv, flagname, note, exit=(2,), regex=(), absent=(), empty=(), names=None, **kw):
        s.add("flags." + id, "flags", argv, expect_exit=list(exit), stderr_has=[flagname] if names is None else names,
              stderr_regex=list(regex), absent=list(absent), empty=list(empty), note=note, **kw)

    infer_ds = ["{bin}", "infer", "--model", "geometric", "--size", NET, "--data", DS_GOOD, "--out", "{scratch}/out"]
    no_frames = [r"infer \d+/\d+", r"eval \d+/\d+"]
    for v in ["-5", "0", "99999999999", "abc", "2.5"]:
        flag("ransac_iterations_" + v.replace("-", "neg").replace(".", "_"), infer_ds + ["--ransac-iterations", v],
             "--ransac-iterations", "--ransac-iterations %s: a usage error before any frame (exit 1 per frame today "
                                    "for -5)" % v, empty=["{scratch}/out"], stdout_not_regex=no_frames)
    for v in ["-1", "nan", "inf", "1e999", "0"]:
        flag("max_angle_" + v.replace("-", "neg"), infer_ds + ["--max-angle", v], "--max-angle",
             "--max-angle %s" % v, empty=["{scratch}/out"], stdout_not_regex=no_frames)
    for v in ["-0.5", "0", "nan"]:
        flag("max_height_" + v.replace("-", "neg").replace(".", "_"), infer_ds + ["--max-height", v], "--max-height",
             "--max-height %s" % v, empty=["{scratch}/out"], stdout_not_regex=no_frames)
    base_infer = infer_ds[:4] + infer_ds[6:]  # without --size
    for v in ["0x0", "-64x64", "64x", "x64", "64X64", "64x64x64", "63x64", "64x63", "99999999999x64", "", "64*64",
              "0x64"]:
        flag("size_" + (v.strip() or "empty").replace("-", "neg").replace("*", "star").replace(" ", "sp"),
             base_infer + ["--size", v], "--size", "--size '%s'" % v, empty=["{scratch}/out"],
             stdout_not_regex=no_frames)
    for arch, bad, rule in [("fusenet", "40x48", "FuseNet takes multiples of 16, at least 32x32"),
                            ("sne-roadseg", "48x48", "SNE-RoadSeg takes multiples of 32, at least 32x32")]:
        flag("size_rule_" + arch.replace("-", "_"), ["{bin}", "infer", "--variant", arch, "--size", bad, "--data",
                                                     DS_GOOD, "--out", "{scratch}/out"], "--size",
             "--size %s for %s: that model's own rule, not every model's" % (bad, arch), regex=[re.escape(rule)],
             empty=["{scratch}/out"], stdout_not_regex=no_frames)
    flag("size_65536_bench", ["{bin}", "bench", "--variant", "b1", "--size", "65536x65536", "--rounds", "1",
                              "--no-sensor"], "--size", "65536x65536: std::bad_alloc today; a clear check up front",
         exit=(1, 2))
    flag("size_16384_bench", ["{bin}", "bench", "--variant", "b1", "--size", "16384x16384", "--rounds", "1",
                              "--no-sensor"], "--size", "a size the device cannot hold: clear message, no ballooning",
         exit=(1, 2))
    flag("size_65536_validate", ["{bin}", "validate", "--variant", "b1", "--size", "65536x65536"], "--size",
         "validate at 65536x65536", exit=(1, 2))
    flag("size_16384_infer", infer_ds[:4] + ["--size", "16384x16384"] + infer_ds[6:], "--size",
         "geometric infer at 16384x16384 (1 GB per float plane)", exit=(1, 2), empty=["{scratch}/out"],
         stdout_not_regex=no_frames)
    for cmd in ["validate", "bench"]:
        extra = ["--size", NET] + (["--rounds", "1", "--no-sensor"] if cmd == "bench" else [])
        flag(cmd + "_variant_b9", ["{bin}", cmd, "--variant", "b9"] + extra, "--variant",
             "--variant b9: exit 2 up front", regex=["b9"])
        flag(cmd + "_variant_empty", ["{bin}", cmd, "--variant", ""] + extra, "--variant", "--variant ''")
        flag(cmd + "_seed_neg", ["{bin}", cmd, "--variant", "b1", "--seed", "-1"] + extra, "--seed", "--seed -1")
        flag(cmd + "_seed_abc", ["{bin}", cmd, "--variant", "b1", "--seed", "abc"] + extra, "--seed", "--seed abc")
    for v in ["0", "-3", "1000000000000"]:
        flag("bench_rounds_" + v.replace("-", "neg"), ["{bin}", "bench", "--variant", "b1", "--size", NET, "--rounds", v,
                                                       "--no-sensor"], "--rounds", "--rounds %s" % v)
    flag("bench_torch_rounds_neg", ["{bin}", "bench", "--variant", "b1", "--size", NET, "--rounds", "1",
                                    "--torch-rounds", "-1", "--no-sensor"], "--torch-rounds", "--torch-rounds -1")
    for nm, argv, fl in [("format", infer_ds + ["--format", "foo"], "--format"),
                         ("model", infer_ds[:2] + ["--model", "foo"] + infer_ds[4:], "--model"),
                         ("depth_input", infer_ds + ["--depth-input", "foo"], "--depth-input"),
                         ("protocol", eval_data(DS_GOOD, ["--protocol", "foo"])[0], "--protocol"),
                         ("split", infer_ds + ["--split", "foo"], "--split"),
                         ("sne", normals_cmd(DEP, CAL, extra=["--sne", "foo"])[0], "--sne"),
                         ("depth_format", depth_cmd(LID, CAL, "foo")[0], "--format")]:
        flag("enum_" + nm, argv, fl, "%s foo: exit 2 naming the flag" % fl,
             empty=["{scratch}/out"], stdout_not_regex=no_frames)
    for v in ["0", "-1", "nan", "inf"]:
        flag("depth_scale_" + v.replace("-", "neg"), normals_cmd(DEP, CAL, extra=["--depth-scale", v])[0],
             "--depth-scale", "--depth-scale %s" % v, absent=["{scratch}/n.npy"])
    for v in ["99", "-1", "nosuchdevice"]:
        flag("device_" + v.replace("-", "neg"), net(B1ST, RGB, SN, device=v)[0], "--device", "--device %s" % v,
             absent=["{scratch}/logits.npy"], names=[], regex=[r"--device|" + v])
    flag("unknown_flag", infer_ds + ["--bogus"], "--bogus", "an unknown flag")
    flag("missing_value", infer_ds + ["--size"], "--size", "--size at the end without a value")
    flag("net_depth_for_offnet", net(B1ST, RGB, SN, second="--depth")[0], "--depth",
         "OFF-Net takes --sn, not --depth", absent=["{scratch}/logits.npy"])
    flag("convert_one_arg", ["{bin}", "convert", B1ST], "convert", "one positional argument", names=[],
         regex=[r"IN OUT|two arguments|argument"])
    flag("convert_three_args", ["{bin}", "convert", B1ST, "{scratch}/a.safetensors", "{scratch}/b.safetensors"],
         "convert", "three positional arguments", names=[], regex=[r"IN OUT|two arguments|argument"],
         absent=["{scratch}/a.safetensors", "{scratch}/b.safetensors"])
    flag("infer_image_no_calib", ["{bin}", "infer", "--model", "geometric", "--image", IMG, "--depth", DEP, "--out",
                                  "{scratch}/out"], "--calib", "--image without --calib", empty=["{scratch}/out"])
    oe = s.out / "ds_out_empty"
    write_sequence(oe, fr, stamps[:1])
    (oe / "testing" / "seq0").rename(oe / "testing" / "offnet_hostile_out_empty")
    flag("out_empty", infer_ds[:6] + ["--data", "{cases}/ds_out_empty", "--out", ""], "--out",
         "--out '': exit 0 today, writing the frame's pictures to /<sequence>/ at the file-system root",
         exit=(1, 2), absent=["/offnet_hostile_out_empty", "{scratch}/offnet_hostile_out_empty"],
         cleanup=["/offnet_hostile_out_empty"], stdout_not_regex=no_frames)
    flag("fp16_on_cpu", ["{bin}", "bench", "--variant", "b1", "--size", NET, "--device", "cpu", "--fp16-storage",
                         "--rounds", "1", "--no-sensor"], "--fp16-storage", "fp16 storage on the CPU reference",
         names=[], regex=[r"--fp16-storage|fp16"])

    # ========================= outputs: bad places, full disks, unsupported formats ===========
    OUT = "output"
    s.path("out/a_file").write_bytes(b"x")
    AFILE = "{cases}/out/a_file"
    fail(s, "output.infer_out_under_file", OUT, (infer_ds[:-1] + [AFILE + "/sub"], [], []), ["a_file"],
         "--out below a regular file: 'filesystem error' today", expect_exit=(1, 2), stdout_not_regex=no_frames)
    fail(s, "output.infer_out_in_proc", OUT, (infer_ds[:-1] + ["/proc/offnet-hostile/out"], [], []),
         ["/proc/offnet-hostile/out"], "--out where no folder can be made", expect_exit=(1, 2), stdout_not_regex=no_frames)
    def net_out(path):
        a = net(B1ST, RGB, SN)[0]
        a[a.index("--out") + 1] = path
        return a, [], []

    fail(s, "output.net_out_under_file", OUT, net_out(AFILE + "/logits.npy"), ["a_file"],
         "net --out below a regular file (exit 1, or 2 when checked up front)", expect_exit=(1, 2))
    fail(s, "output.net_out_is_directory", OUT, net_out("{scratch}"), ["{scratch}"], "net --out is a folder",
         regex=[r"(?i)is a directory|a folder|directory"], expect_exit=(1, 2))
    fail(s, "output.net_out_dev_full", OUT, net_out("/dev/full"), ["/dev/full"], "logits written to /dev/full")
    fail(s, "output.convert_dev_full", OUT, (["{bin}", "convert", B1ST, "/dev/full"], [], []), ["/dev/full"],
         "safetensors written to /dev/full")
    fail(s, "output.eval_json_dev_full", OUT, (eval_data(DS_GOOD)[0][:-4] + ["--json", "/dev/full"], [], []),
         ["/dev/full"], "eval --json /dev/full")
    fail(s, "output.eval_json_missing_dir", OUT, (eval_data(DS_GOOD)[0][:-4] + ["--json", "{scratch}/no/dir/e.json"],
                                                  [], []), ["{scratch}/no/dir/e.json"],
         "eval --json in a missing folder (exit 1, or 2 when checked up front)", expect_exit=(1, 2),
         stdout_not_regex=no_frames)
    fail(s, "output.validate_json_dev_full", OUT, (["{bin}", "validate", "--variant", "b1", "--size", NET, "--json",
                                                    "/dev/full"], [], []), ["/dev/full"], "validate --json /dev/full")
    fail(s, "output.bench_json_dev_full", OUT, (["{bin}", "bench", "--variant", "b1", "--size", NET, "--rounds", "1",
                                                 "--no-sensor", "--json", "/dev/full"], [], []), ["/dev/full"],
         "bench --json /dev/full")
    a = depth_cmd(LID, CAL)[0]
    a[a.index("--sparse") + 1] = "/dev/full"
    fail(s, "output.depth_sparse_dev_full", OUT, (a, ["{scratch}/dense.png"], []), ["/dev/full"],
         "depth --sparse /dev/full (a name without .png may be refused up front: exit 1 or 2); no dense picture "
         "left behind", expect_exit=(1, 2))
    a = normals_cmd(DEP, CAL)[0]
    a[a.index("--out") + 1] = "/dev/full"
    fail(s, "output.normals_out_dev_full", OUT, (a, ["{scratch}/n.png"], []), ["/dev/full"], "normals --out /dev/full")
    a = normals_cmd(DEP, CAL)[0]
    a[a.index("--png") + 1] = "/dev/full"
    fail(s, "output.normals_png_dev_full", OUT, (a, ["{scratch}/n.npy"], []), ["/dev/full"],
         "normals --png /dev/full (exit 1, or 2 up front); no n.npy left behind", expect_exit=(1, 2))
    s.add("output.devices_stdout_dev_full", OUT, ["{bin}", "devices", "--json"], expect_exit=[1],
          stderr_regex=[r"(?i)stdout|standard output|/dev/full"], stdout_to="/dev/full",
          note="the device list written to a full stdout: exit 0 today")
    s.add("output.eval_stdout_dev_full", OUT, eval_data(DS_GOOD)[0], expect_exit=[1],
          stderr_regex=[r"(?i)stdout|standard output|/dev/full"], stdout_to="/dev/full",
          absent=[], empty=[], note="eval's metrics printed to a full stdout")
    # a full disk for every file: RLIMIT_FSIZE (SIGXFSZ ignored, writes past the limit fail with EFBIG)
    for id, cmd, lim, names, note in [
        ("infer_full_disk", infer_frame(IMG, CAL, depth=DEP), 700, [r"_prob\.png|_overlay\.png"],
         "infer with a 700-byte disk: the mask fits, the probability picture does not"),
        ("eval_masks_full_disk", eval_data(DS_GOOD), 700, [r"\.png"], "eval --masks on a full disk"),
        ("eval_json_full_disk", (eval_data(DS_GOOD)[0][:-2], ["{scratch}/eval.json"], []), 64, [r"eval\.json"],
         "eval --json on a 64-byte disk"),
        ("net_full_disk", net(B1ST, RGB, SN), 1024, [r"logits\.npy"], "net: a 2 kB logits .npy on a 1 kB disk"),
        ("convert_full_disk", convert(B1ST), 1 << 20, [r"out\.safetensors"], "convert: 57 MB on a 1 MB disk"),
        ("depth_full_disk", depth_cmd(LID, CAL), 512, [r"sparse\.png|dense\.png"], "depth on a 512-byte disk"),
        ("normals_full_disk", normals_cmd(DEP, CAL), 4096, [r"n\.npy|n\.png"], "normals: 184 kB of .npy on 4 kB"),
    ]:
        argv, ab, em = cmd
        s.add("output." + id, OUT, argv, expect_exit=[1], stderr_regex=names, absent=[], empty=[], fsize_limit=lim,
              note=note + ": empty or partial files and exit 0 today; must be exit 1 naming the file, no partial file")
    for id, ext in [("sparse_jpg", "s.jpg"), ("sparse_txt", "s.txt"), ("sparse_no_ext", "s"), ("sparse_bmp", "s.bmp")]:
        a = depth_cmd(LID, CAL)[0]
        a[a.index("--sparse") + 1] = "{scratch}/" + ext
        s.add("output.depth_" + id, OUT, a, expect_exit=[2], stderr_regex=[r"--sparse|" + re_escape(ext)],
              absent=["{scratch}/" + ext, "{scratch}/dense.png"], stdout_not_regex=[r"sparse pixels"],
              note="16-bit depth to '%s': a usage error (exit 2) before anything runs; saturated 8-bit today" % ext)
    a = depth_cmd(LID, CAL)[0]
    a[a.index("--dense") + 1] = "{scratch}/d.jpg"
    s.add("output.depth_dense_jpg", OUT, a, expect_exit=[2], stderr_regex=[r"--dense|d\.jpg"],
          absent=["{scratch}/d.jpg", "{scratch}/sparse.png"], note="16-bit dense depth to .jpg")
    a = normals_cmd(DEP, CAL)[0]
    a[a.index("--png") + 1] = "{scratch}/n.txt"
    s.add("output.normals_png_txt", OUT, a, expect_exit=[2], stderr_regex=[r"--png|n\.txt"],
          absent=["{scratch}/n.txt", "{scratch}/n.npy"], note="--png to a .txt name")

    # ========================= weights given as odd things ==================================
    s.path("ckpt/a_directory.pth").mkdir(exist_ok=True)
    fail(s, "weights.directory", "weights", net("{cases}/ckpt/a_directory.pth", RGB, SN), ["a_directory.pth"],
         "a directory as --weights: says 'empty' today", regex=[r"(?i)is a directory"])
    fail(s, "weights.missing", "weights", net("{cases}/ckpt/no_such.pth", RGB, SN), ["no_such.pth"], "missing checkpoint")
    fail(s, "weights.dev_zero", "weights", net("/dev/zero", RGB, SN), ["/dev/zero"], "a character device of zeros",
         timeout=60)
    fail(s, "weights.empty", "weights", net(s.file("ckpt/empty.pth", b""), RGB, SN), ["empty.pth"], "0-byte checkpoint")
    fail(s, "weights.text", "weights", net(s.file("ckpt/text.pth", b"version https://git-lfs.github.com/spec/v1\noid "
                                                                  b"sha256:abc\nsize 57000000\n"), RGB, SN),
         ["text.pth"], "a Git LFS pointer instead of the checkpoint")
    fail(s, "weights.infer_directory", "weights", (infer_frame(IMG, CAL, depth=DEP)[0][:2] + ["--weights",
                                                   "{cases}/ckpt/a_directory.pth"] + infer_frame(IMG, CAL, depth=DEP)[0][4:],
                                                   [], ["{scratch}/out"]), ["a_directory.pth"],
         "a directory as --weights of infer", regex=[r"(?i)is a directory"])

    # ========================= eval reports and records (merge, --resume) =====================
    # A hand-written report and records file in the tool's schemas (the controls show they are
    # accepted), then each broken in one way: merge and --resume must refuse them naming the file.
    ident = {"model": "geometric", "weights_sha256": None, "size": [160, 96], "protocol": "official",
             "split": "testing", "frames_total": 2, "options": {"format": "orfd"}}

    def report(**over):
        r = {"schema": "offnet-eval/2", "model": "geometric", "model_name": "geometric baseline",
             "protocol": "official", "identity": ident, "shards": [{"index": 0, "count": 1}], "complete": True,
             "missing_shards": [], "confusion": [[10, 2], [1, 7]], "frames": 2, "skipped": 0, "frames_scored_now": 2,
             "seconds": 1.0, "sequences": {"s": {"confusion": [[10, 2], [1, 7]], "frames": 2}},
             "skipped_frames": [], "paper_row": None, "device": "cpu", "info": {}}
        r.update(over)
        return json.dumps(r)

    header = json.dumps({"record": "run", "schema": "offnet-records/1", "identity": ident,
                         "shard": {"index": 0, "count": 1}, "model_name": "geometric baseline", "paper_row": None,
                         "device": "cpu", "info": {}})

    def frame_line(name, counts=None, **over):
        r = {"record": "frame", "sequence": "s", "frame": name, "official": counts or [[5, 1], [0, 4]],
             "full": counts or [[5, 1], [0, 4]]}
        r.update(over)
        return json.dumps(r)

    def merge_case(id, rel, data, note, names=None, regex=(), exit=(1,)):
        path = s.file("merge/" + rel, data)
        out = "{scratch}/merged.json"
        s.add("merge." + id, "merge", ["{bin}", "merge", path, "--json", out], expect_exit=list(exit),
              stderr_has=[base(rel)] if names is None else names, stderr_regex=list(regex), absent=[out], note=note)

    good_report = s.file("merge/good.json", report())
    good_records = s.file("merge/good.jsonl", header + "\n" + frame_line("1") + "\n" + frame_line("2") + "\n")
    s.add("control.merge_report", ctl, ["{bin}", "merge", good_report, "--json", "{scratch}/m.json"], expect_exit=[0],
          expect_files=["{scratch}/m.json"], note="base of the merge report cases")
    s.add("control.merge_records", ctl, ["{bin}", "merge", good_records, "--json", "{scratch}/m.json"],
          expect_exit=[0], expect_files=["{scratch}/m.json"], note="base of the records cases")
    merge_case("report_garbage", "garbage.json", bytes(range(256)) * 4, "binary bytes")
    merge_case("report_empty", "empty.json", b"", "an empty file")
    merge_case("report_truncated", "truncated.json", report()[:100], "cut short")
    merge_case("report_deep", "deep.json", "[" * 200000 + "]" * 200000, "nested 200,000 deep",
               regex=[r"(?i)deeper|nest"])
    merge_case("report_not_object", "array.json", "[1, 2, 3]", "a JSON array")
    merge_case("report_schema", "schema.json", report(schema="offnet-eval/99"), "a future schema",
               regex=[r"schema"])
    merge_case("report_negative", "negative.json", report(confusion=[[-1, 2], [1, 7]]), "a negative count",
               regex=[r"confusion"])
    merge_case("report_float", "float.json", report(confusion=[[1.5, 2], [1, 7]]), "a fractional count",
               regex=[r"confusion"])
    merge_case("report_huge", "huge.json", report(confusion=[[18446744073709551615, 2], [1, 7]]),
               "a count that would overflow the sum", regex=[r"confusion"])
    merge_case("report_shape", "shape.json", report(confusion=[[1, 2, 3], [1, 7]]), "a 2x3 matrix",
               regex=[r"confusion"])
    merge_case("report_sum", "sum.json", report(confusion=[[11, 2], [1, 7]]),
               "sequences that do not add up to the total", regex=[r"add up"])
    merge_case("report_missing_field", "nofield.json", report(identity={"model": "geometric"}),
               "an identity without its fields", regex=[r"weights_sha256"])
    merge_case("report_shard_index", "shardidx.json", report(shards=[{"index": 5, "count": 3}]), "shard 5 of 3",
               regex=[r"shard"])
    merge_case("report_incomplete", "incomplete.json", report(complete=False), "an incomplete merge",
               regex=[r"incomplete"])
    merge_case("report_wrong_type", "type.json", report(frames="two"), "frames as a string", regex=[r"frames"])
    merge_case("records_middle_garbage", "mid.jsonl", header + "\n{oops\n" + frame_line("1") + "\n",
               "an unparsable line in the middle", regex=[r"line 2"])
    merge_case("records_no_header", "nohead.jsonl", frame_line("1") + "\n", "a frame before any header",
               regex=[r"header"])
    merge_case("records_empty", "empty.jsonl", b"", "no header at all", regex=[r"header"])
    merge_case("records_twice", "twice.jsonl", header + "\n" + frame_line("1") + "\n" + frame_line("1") + "\n",
               "a frame recorded twice", regex=[r"twice"])
    merge_case("records_key_twice", "keytwice.jsonl", header + "\n" + frame_line("1").replace("{", '{"frame": "0", ', 1) +
               "\n", "a frame record with its \"frame\" key twice", regex=[r"frame", r"twice"])
    merge_case("records_kind", "kind.jsonl", header + "\n" + json.dumps({"record": "other"}) + "\n",
               "an unknown record kind", regex=[r"record kind"])
    merge_case("records_counts", "counts.jsonl", header + "\n" + frame_line("1", counts=[[1, -2], [0, 4]]) + "\n",
               "a negative count in a frame", regex=[r"line 2"])
    merge_case("records_deep", "deep.jsonl", header + "\n" + "[" * 100000 + "\n", "a line nested 100,000 deep",
               regex=[r"line 2"])
    merge_case("records_skip_empty", "skip.jsonl", header + "\n" + json.dumps(
        {"record": "frame", "sequence": "s", "frame": "1", "skipped": ""}) + "\n", "an empty skip reason",
               regex=[r"skip"])
    merge_case("records_header_differs", "differs.jsonl",
               header + "\n" + header.replace('"size": [160, 96]', '"size": [320, 96]') + "\n",
               "two headers of different runs", regex=[r"differ in size"])
    merge_case("not_json_suffix", "report.txt", report(), "neither .json nor .jsonl", exit=(2,))
    s.add("merge.two_unsharded", "merge", ["{bin}", "merge", good_report, good_report], expect_exit=[1],
          stderr_regex=[r"shard 0/1 is in both"], note="the same report twice")
    s.add("merge.missing_file", "merge", ["{bin}", "merge", "{cases}/merge/absent.json"], expect_exit=[1],
          stderr_has=["absent.json"], note="no such file")
    s.add("merge.no_inputs", "merge", ["{bin}", "merge"], expect_exit=[2], stderr_has=["merge"], note="nothing to merge")
    # --resume of a broken records file: refused before any frame, naming it.
    for id, rel in (("resume_garbage", "merge/mid.jsonl"), ("resume_other_run", "merge/differs.jsonl")):
        argv, ab, em = eval_data(DS_GOOD, ["--resume", "{cases}/" + rel])
        s.add("merge." + id, "merge", argv, expect_exit=[1], stderr_has=[base(rel)], absent=ab, empty=em,
              note="eval --resume " + rel)
    # Sharding and frame-list flags.
    for id, extra, name in (("shard_out_of_range", ["--shard", "3/3"], "--shard"),
                            ("shard_malformed", ["--shard", "one/two"], "--shard"),
                            ("shard_zero", ["--shard", "0/0"], "--shard"),
                            ("shard_count_without_auto", ["--shard-count", "3"], "--shard-count"),
                            ("records_and_resume", ["--records", "{scratch}/a.jsonl", "--resume", "{scratch}/b.jsonl"],
                             "--resume"),
                            ("records_missing_folder", ["--records", "{scratch}/no/such/r.jsonl"], "--records")):
        argv, ab, em = eval_data(DS_GOOD, extra)
        s.add("flags." + id, "flags", argv, expect_exit=[2], stderr_has=[name], absent=ab, empty=em, note=str(extra))

    # ========================= portability reports (validate --compare) =======================
    # A hand-written report in the tool's schema (the control compares it with itself), then each
    # broken in one way: --compare must refuse it with exit 2 (1 means an accuracy regression),
    # naming the file and what was expected.
    def cell(**over):
        c = {"model": "offnet-b1", "op": "block1.0.attn.q", "max_abs": 1e-6, "max_rel": 1e-5, "nmse": 1e-13,
             "margin": 0.01, "tolerance": "gemm", "tol_abs": 2e-4, "tol_rel": 2e-4, "tol_nmse": 1e-10,
             "violations": 0, "passed": True, "variant": "gemm_vec4", "device_ms": 0.3}
        c.update(over)
        return c

    def preport(cells=None, **over):
        r = {"schema": "offnet-portability/1", "tool": {"name": "offnet"}, "cpu": None, "network_size": [64, 64],
             "frame": None, "models": [], "lavapipe_widths": None, "passed": True,
             "configurations": [{"key": "llvmpipe w256 fp32", "storage": "fp32", "lavapipe_width": None,
                                 "device": {"name": "llvmpipe"}, "status": "ok", "error": None, "seconds": 1.0,
                                 "cells": [cell()] if cells is None else cells}]}
        r.update(over)
        return json.dumps(r)

    good_p = s.file("portability/good.json", preport())
    s.add("control.compare_reports", ctl, ["{bin}", "validate", "--compare", good_p, good_p, "--json",
                                           "{scratch}/c.json"], expect_exit=[0], expect_files=["{scratch}/c.json"],
          note="base of the portability report cases")

    def compare_case(id, rel, data, note, regex=()):
        path = s.file("portability/" + rel, data)
        s.add("portability." + id, "portability", ["{bin}", "validate", "--compare", good_p, path, "--json",
                                                   "{scratch}/c.json"], expect_exit=[2], stderr_has=[base(rel)],
              stderr_regex=list(regex), absent=["{scratch}/c.json"], note=note)

    compare_case("garbage", "garbage.json", bytes(range(256)) * 4, "binary bytes")
    compare_case("empty", "empty.json", b"", "an empty file")
    compare_case("truncated", "truncated.json", preport()[:120], "cut short")
    compare_case("deep", "deep.json", "[" * 200000 + "]" * 200000, "nested 200,000 deep", regex=[r"(?i)deeper|nest"])
    compare_case("array", "array.json", "[1, 2]", "a JSON array", regex=[r"schema"])
    compare_case("other_schema", "eval.json", preport(schema="offnet-eval/2"), "an eval report", regex=[r"schema"])
    compare_case("no_size", "nosize.json", preport(network_size=None), "no network_size", regex=[r"network_size"])
    compare_case("configs_object", "configs.json", preport(configurations={}), "configurations as an object",
                 regex=[r"configurations"])
    compare_case("cell_no_op", "noop.json", preport(cells=[{"model": "m", "passed": True}]), "a cell without its op",
                 regex=[r"op"])
    compare_case("cell_margin_text", "margin.json", preport(cells=[cell(margin="small")]), "a margin as text",
                 regex=[r"margin"])
    compare_case("cell_passed_text", "passedtext.json", preport(cells=[cell(passed="yes")]), "passed as text",
                 regex=[r"passed"])
    compare_case("other_size", "size.json", preport(network_size=[128, 64]), "another network size",
                 regex=[r"different sizes"])
    # The configuration fields --compare reads (once a const lookup of a missing key: undefined
    # behaviour, fuzz/regressions/portability_report/).
    no_storage = json.loads(preport())
    del no_storage["configurations"][0]["storage"]
    compare_case("config_no_storage", "nostorage.json", json.dumps(no_storage), "a configuration without its storage",
                 regex=[r"storage"])
    no_error = json.loads(preport(cells=[cell(op="(did not run)", passed=False, margin=None)]))
    del no_error["configurations"][0]["error"]
    compare_case("config_no_error", "noerror.json", json.dumps(no_error), "a part that did not run, no error field",
                 regex=[r"error"])
    # A key twice in one object: nlohmann keeps the last copy, so a cell could say "passed": true and
    # then false and be read as the second.
    good_text = preport()
    compare_case("key_twice_top", "keytwice.json", good_text.replace('{', '{"schema": "x", ', 1),
                 "\"schema\" twice at the top", regex=[r"schema", r"twice"])
    last_passed = good_text.rfind('"passed": ')  # the cell's (the report's own comes first)
    compare_case("key_twice_cell", "passedtwice.json",
                 good_text[:last_passed] + '"passed": false, ' + good_text[last_passed:],
                 "a cell's \"passed\" twice", regex=[r"passed", r"twice"])
    compare_case("size_float", "sizefloat.json", preport(network_size=[6.4e19, 64]), "a width past int's range",
                 regex=[r"network_size"])
    s.add("portability.missing_file", "portability", ["{bin}", "validate", "--compare", good_p,
                                                      "{cases}/portability/absent.json"], expect_exit=[2],
          stderr_has=["absent.json"], note="no such report")
    for id, argv, name in (
            ("one_report", ["--compare", good_p], "--compare"),
            ("three_reports", ["--compare", good_p, good_p, good_p], "--compare"),
            ("error_factor", ["--compare", good_p, good_p, "--error-factor", "0.5"], "--error-factor"),
            ("time_ratio", ["--compare", good_p, good_p, "--time-ratio", "abc"], "--time-ratio"),
            ("compare_with_device", ["--compare", good_p, good_p, "--device", "0"], "--device"),
            ("compare_with_storages", ["--compare", good_p, good_p, "--storages", "fp16"], "--storages"),
            ("compare_with_data", ["--compare", good_p, good_p, "--data", "{cases}"], "--data"),
            ("widths_alone", ["--lavapipe-widths", "128"], "--lavapipe-widths"),
            ("widths_bad", ["--all-devices", "--lavapipe-widths", "100"], "--lavapipe-widths"),
            ("widths_empty", ["--all-devices", "--lavapipe-widths", ","], "--lavapipe-widths"),
            ("widths_twice", ["--all-devices", "--lavapipe-widths", "256,128,256"], "256 is listed twice"),
            ("all_with_device", ["--all-devices", "--device", "0"], "--device"),
            ("timeout_neg", ["--all-devices", "--timeout-s", "-1"], "--timeout-s"),
            ("timeout_alone", ["--timeout-s", "5"], "--timeout-s"),
            ("storages_bad", ["--storages", "fp64", "--size", NET], "--storages"),
            ("models_bad", ["--models", "b1,b9", "--size", NET], "--models"),
            ("models_and_variant", ["--models", "b1", "--variant", "b1", "--size", NET], "--models"),
            ("positional", ["stray.json", "--size", NET], "stray.json")):
        s.add("flags.validate_" + id, "flags", ["{bin}", "validate"] + argv, expect_exit=[2], stderr_has=[name],
              note="validate " + " ".join(argv[:3]))
    s.add("flags.validate_html_missing_folder", "flags", ["{bin}", "validate", "--variant", "b1", "--size", NET,
                                                          "--html", "{scratch}/no/such/r.html"], expect_exit=[1, 2],
          stderr_has=["--html"], note="--html into a folder that does not exist: refused before any work")
    argv = ["{bin}", "eval", "--model", "geometric", "--size", NET, "--shard", "auto", "--data", DS_GOOD]
    s.add("flags.shard_auto_outside", "flags", argv, expect_exit=[2], stderr_has=["SLURM_ARRAY_TASK_ID"],
          env={"SLURM_ARRAY_TASK_ID": None, "JOB_COMPLETION_INDEX": None}, note="--shard auto outside Slurm and k8s")
    s.add("flags.frames_missing", "flags", ["{bin}", "eval", "--model", "geometric", "--size", NET, "--frames",
                                            "{cases}/merge/no_list.txt"], expect_exit=[1], stderr_has=["no_list.txt"],
          note="--frames names no file")
    s.add("flags.frames_garbage", "flags", ["{bin}", "eval", "--model", "geometric", "--size", NET, "--frames",
                                            s.file("merge/list_garbage.txt", bytes(range(1, 256)) * 8)],
          expect_exit=[2], stderr_has=["list_garbage.txt"], note="--frames of binary bytes")

    # ========================= ROS inputs: PCD / PLY clouds, camera_info YAML =================
    good_cam = ("image_width: 64\nimage_height: 32\n"
                "camera_matrix: {rows: 3, cols: 3, data: [50, 0, 32, 0, 50, 16, 0, 0, 1]}\n"
                "lidar_to_camera: [[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]]\n")
    CAM = s.file("ros/camera.yaml", good_cam)
    pts = np.array([[5, 0.5, 0.2, 1], [6, -0.5, 0.1, 1], [7, 0.2, -0.3, 1], [8, 1.0, 0.4, 1]], "<f4")
    pcd_head = ("VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
                "WIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA {kind}\n")

    def pcd(kind, body, n=4, head=None):
        return (head or pcd_head).format(n=n, kind=kind).encode() + body

    def ply(fmt, body, n=4, props="property float x\nproperty float y\nproperty float z\n"):
        return ("ply\nformat %s 1.0\nelement vertex %d\n%send_header\n" % (fmt, n, props)).encode() + body

    ascii_body = "".join("%g %g %g %g\n" % tuple(p) for p in pts).encode()
    GOOD_PCD = s.file("ros/good.pcd", pcd("binary", pts.tobytes()))

    def ros_depth(cloud, camera):
        return ["{bin}", "depth", "--cloud", cloud, "--camera", camera, "--sparse", "{scratch}/s.png", "--dense",
                "{scratch}/d.png"]

    s.add("control.depth_pcd_yaml", ctl, ros_depth(GOOD_PCD, CAM), expect_exit=[0],
          expect_files=["{scratch}/s.png"], note="base of the cloud and camera YAML cases")
    s.add("control.depth_ply_ascii", ctl, ros_depth(s.file("ros/good.ply", ply("ascii", b"5 0.5 0.2\n6 0 0\n7 0 0\n8 0 0\n")),
                                                    CAM), expect_exit=[0], expect_files=["{scratch}/s.png"])
    soa = b"".join(pts[:, k].tobytes() for k in range(4))
    lit = bytes([31]) + soa[:32] + bytes([len(soa) - 33]) + soa[32:]
    cloud_cases = [
        ("pcd_no_data", "nodata.pcd", b"VERSION 0.7\nFIELDS x y z\n", r"DATA"),
        ("pcd_points_huge", "huge.pcd", pcd("binary", pts.tobytes(), n=1 << 27), r"need|bytes"),
        ("pcd_points_beyond", "beyond.pcd", pcd("binary", pts.tobytes(), n=10 ** 11), r"more than"),
        ("pcd_truncated", "trunc.pcd", pcd("binary", pts.tobytes()[:40]), r"truncated"),
        ("pcd_ascii_short", "ashort.pcd", pcd("ascii", ascii_body[:30]), r"point"),
        ("pcd_ascii_word", "aword.pcd", pcd("ascii", ascii_body.replace(b"6 ", b"six ", 1)), r"not a number"),
        ("pcd_no_z", "noz.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("x y z intensity", "x y w intensity")),
         r"'z'"),
        ("pcd_x_uint8", "xu8.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("TYPE F F F F", "TYPE U F F F")),
         r"'x'"),
        ("pcd_size_3", "size3.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("SIZE 4 4 4 4", "SIZE 3 4 4 4")),
         r"SIZE"),
        ("pcd_type_bogus", "type.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("TYPE F F F F", "TYPE F F F Q")),
         r"TYPE"),
        ("pcd_fields_mismatch", "fmis.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("COUNT 1 1 1 1", "COUNT 1 1 1")),
         r"FIELDS"),
        ("pcd_width_height", "wh.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("HEIGHT 1", "HEIGHT 3")),
         r"POINTS"),
        ("pcd_count_huge", "counthuge.pcd", pcd("binary", pts.tobytes(), head=pcd_head.replace("COUNT 1 1 1 1", "COUNT 1 1 1 99999999")),
         r"COUNT"),
        ("pcd_lzf_lie", "lzflie.pcd", pcd("binary_compressed", struct.pack("<II", len(lit), 1 << 30) + lit), r"size"),
        ("pcd_lzf_backref", "lzfback.pcd", pcd("binary_compressed", struct.pack("<II", 3, 64) + bytes([0x20, 0x10, 0x00])),
         r"back-reference"),
        ("pcd_lzf_short", "lzfshort.pcd", pcd("binary_compressed", struct.pack("<II", len(lit) - 5, 64) + lit[:-5]),
         r"compressed"),
        ("pcd_lzf_past_end", "lzfend.pcd", pcd("binary_compressed", struct.pack("<II", 1 << 20, 64) + lit), r"past the end"),
        ("pcd_all_nan", "nan.pcd", pcd("binary", np.full((4, 4), np.nan, "<f4").tobytes()), r"NaN"),
        ("pcd_binary_garbage", "garbage.pcd", bytes(range(256)) * 16, r"PCD"),
        ("ply_not_ply", "notply.ply", b"plx\nformat ascii 1.0\n", r"ply"),
        ("ply_big_endian", "be.ply", ply("binary_big_endian", pts[:, :3].tobytes()), r"format"),
        ("ply_vertex_huge", "vhuge.ply", ply("binary_little_endian", pts[:, :3].tobytes(), n=1 << 27), r"need|truncated"),
        ("ply_truncated", "trunc.ply", ply("binary_little_endian", pts[:, :3].tobytes()[:20]), r"truncated"),
        ("ply_list_in_vertex", "list.ply", ply("binary_little_endian", pts[:, :3].tobytes(),
                                              props="property float x\nproperty float y\nproperty float z\n"
                                                    "property list uchar int idx\n"), r"list"),
        ("ply_no_end_header", "noend.ply", b"ply\nformat ascii 1.0\nelement vertex 1\n", r"end_header"),
        ("ply_bad_type", "btype.ply", ply("ascii", ascii_body, props="property float x\nproperty quad y\nproperty float z\n"),
         r"type"),
        ("ply_ascii_short", "ashort.ply", ply("ascii", b"5 0.5 0.2\n"), r"vert"),
        ("ply_no_vertex", "novert.ply", b"ply\nformat ascii 1.0\nelement face 0\nend_header\n", r"vertex"),
        # Duplicates: which copy the writer meant cannot be known, so none is taken (issue 33).
        ("pcd_field_twice", "fieldtwice.pcd", pcd("binary", pts.tobytes(),
                                                  head=pcd_head.replace("x y z intensity", "x x y z")), r"twice"),
        ("pcd_line_twice", "linetwice.pcd", pcd("binary", pts.tobytes(),
                                                head=pcd_head.replace("HEIGHT 1\n", "HEIGHT 1\nHEIGHT 1\n")), r"twice"),
        ("ply_two_vertex_elements", "twovert.ply",
         ply("ascii", b"5 0.5 0.2\n6 0 0\n7 0 0\n8 0 0\n5 0 0\n",
             props="property float x\nproperty float y\nproperty float z\nelement vertex 1\nproperty float x\n"
                   "property float y\nproperty float z\n"), r"twice"),
        ("ply_property_twice", "proptwice.ply",
         ply("ascii", b"5 0.5 0.2 1\n6 0 0 1\n7 0 0 1\n8 0 0 1\n",
             props="property float x\nproperty float x\nproperty float y\nproperty float z\n"), r"twice"),
    ]
    for id, rel, data, rx in cloud_cases:
        path = s.file("ros/" + rel, data)
        s.add("ros." + id, "ros", ros_depth(path, CAM), expect_exit=[1], stderr_has=[rel], stderr_regex=[rx],
              absent=["{scratch}/s.png", "{scratch}/d.png"], note="cloud " + rel)
    cam_cases = [
        ("yaml_deep", "deep.yaml", good_cam + "x: " + "[" * 5000 + "]" * 5000 + "\n", r"nested"),
        ("yaml_indent", "indent.yaml", good_cam + "".join(" " * k + "k%d:\n" % k for k in range(0, 400, 2)),
         r"indented"),
        ("yaml_alias_bomb", "bomb.yaml", good_cam + "a: &a [1, 2]\nb: &b [*a, *a]\nc: [*b, *b]\n", r"alias"),
        ("yaml_big", "big.yaml", good_cam + "# " + "x" * (2 << 20) + "\n", r"1 MiB"),
        ("yaml_no_extrinsics", "noext.yaml", good_cam.split("lidar_to_camera")[0], r"lidar_to_camera"),
        ("yaml_nan", "nan.yaml", good_cam.replace("50, 0, 32", ".nan, 0, 32"), r"non-finite|focal"),
        ("yaml_rows", "rows.yaml", good_cam.replace("rows: 3, cols: 3", "rows: 2, cols: 3"), r"camera_matrix"),
        ("yaml_not_map", "list.yaml", "- 1\n- 2\n", r"mapping"),
        ("yaml_syntax", "syntax.yaml", "image_width: [1, 2\n", r"camera YAML"),
        ("yaml_width_zero", "w0.yaml", good_cam.replace("image_width: 64", "image_width: 0"), r"image size"),
        ("yaml_width_text", "wtext.yaml", good_cam.replace("image_width: 64", "image_width: wide"), r"camera YAML"),
        ("yaml_not_rigid", "rigid.yaml", good_cam.replace("[0, 0, 0, 1]]", "[0, 0, 1, 1]]"), r"rigid"),
        ("yaml_binary", "binary.yaml", bytes(range(256)) * 8, r"camera YAML"),
        # Third round (issue 33): a key twice, ragged rows, a scaled or mirrored "rotation".
        ("yaml_key_twice", "keytwice.yaml", good_cam + "image_width: 128\n", r"appears twice"),
        ("yaml_nested_key_twice", "nestedtwice.yaml",
         good_cam.replace("{rows: 3, cols: 3,", "{rows: 3, rows: 3, cols: 3,"), r"appears twice"),
        ("yaml_ragged", "ragged.yaml", good_cam.replace("[0, 0, -1, 0]", "[0, 0, -1]"), r"row 1 has 3 numbers"),
        ("yaml_scaled", "scaled.yaml", good_cam.replace(
            "[[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0]", "[[0, -1000, 0, 0], [0, 0, -1000, 0], [1000, 0, 0, 0]"),
         r"not orthonormal"),
        ("yaml_mirror", "mirror.yaml", good_cam.replace("[1, 0, 0, 0], [0, 0, 0, 1]]", "[-1, 0, 0, 0], [0, 0, 0, 1]]"),
         r"determinant"),
    ]
    for id, rel, data, rx in cam_cases:
        path = s.file("ros/" + rel, data)
        s.add("ros." + id, "ros", ros_depth(GOOD_PCD, path), expect_exit=[1], stderr_has=[rel], stderr_regex=[rx],
              absent=["{scratch}/s.png", "{scratch}/d.png"], note="camera " + rel)
    s.add("flags.depth_cloud_and_lidar", "flags", ros_depth(GOOD_PCD, CAM) + ["--lidar", GOOD_PCD], expect_exit=[2],
          stderr_has=["--cloud"], note="--cloud and --lidar together")

    # ========================= environment, limits, the Python-free rest of issue 33 ==========
    # Every variable the tool reads is parsed strictly (LP_NATIVE_VECTOR_WIDTH=7 crashed inside
    # Mesa; a FIFO as OFFNET_CPUINFO blocked forever; /dev/zero read without end).
    env_cases = [
        ("vector_width_7", {"LP_NATIVE_VECTOR_WIDTH": "7"}, ["devices"], 2, r"expected 128, 256 or 512"),
        ("vector_width_sign", {"LP_NATIVE_VECTOR_WIDTH": "+256"}, ["devices"], 2, r"expected 128, 256 or 512"),
        ("cpuinfo_dev_zero", {"OFFNET_CPUINFO": "/dev/zero"}, ["devices"], 1, r"not a regular file"),
        ("cpuinfo_directory", {"OFFNET_CPUINFO": "{cases}"}, ["devices"], 1, r"is a directory"),
        ("linear_block_negative", {"OFFNET_LINEAR_BLOCK": "-16x4"}, ["bench", "--ops", "--rounds", "1"], 2,
         r"expected a ROWSxCOL4 block"),
        ("attention_queries_5", {"OFFNET_ATTENTION_QUERIES": "5"}, ["bench", "--ops", "--rounds", "1"], 2,
         r"expected 1, 4, 8 or 16"),
    ]
    for id, env, args, code, rx in env_cases:
        s.add("env." + id, "env", ["{bin}"] + args, expect_exit=[code], stderr_has=[next(iter(env))],
              stderr_regex=[rx], env=env, timeout=60, note="environment " + " ".join("%s=%s" % kv for kv in env.items()))
    # A size the tool takes but the device cannot hold in one frame: the device's limit, in the
    # user's terms, before any allocation (it was "binding 1 ('frame.keys') is ... bytes").
    big_depth = ["{bin}", "depth", "--lidar", KLID, "--calib", KCAL, "--format", "kitti", "--size", "8192x8192",
                 "--sparse", "{scratch}/sparse.png", "--dense", "{scratch}/dense.png"]
    fail(s, "limit.depth_8192", "limit", (big_depth, ["{scratch}/sparse.png", "{scratch}/dense.png"], []),
         ["8192x8192", "maxStorageBufferRange"],
         "depth at 8192x8192 on a device whose one binding holds 2^27 bytes", regex=[r"e\.g\. \d+x\d+"])
    # A version-2 .npy whose header is aligned to nothing: numpy.load reads it, so the tool does.
    unaligned = s.file("npy/v2_unaligned.npy", npy_bytes(
        rgb, version=(2, 0), pad=False, header="{'descr': '<f4', 'fortran_order': False, 'shape': (1, 3, 64, 64), }\n"))
    s.add("valid.npy_v2_unaligned_header", "valid", net(B1ST, unaligned, SN)[0], expect_exit=[0],
          expect_files=["{scratch}/logits.npy"], note="a v2 .npy header padded to no boundary (numpy.load reads it)")
    # --records must be a regular file (it said "/dev/full exists: ... remove it").
    fail(s, "output.records_dev_full", "output", eval_data(DS_GOOD, ["--records", "/dev/full"]), ["/dev/full"],
         "--records naming a character device", expect_exit=(2,), regex=[r"regular file"])

    # ========================= signals ======================================================
    sig_ds = s.out / "ds_signal"
    seq = sig_ds / "testing" / "seq0"
    for sub in ("image_data", "dense_depth", "calib", "gt_image"):
        (seq / sub).mkdir(parents=True, exist_ok=True)
    src = REPO / "data" / "orfd-examples" / "y0613_1242"
    gt_big = np.zeros((720, 1280, 3), np.uint8)
    gt_big[400:] = 255
    gt_png = png_bytes(gt_big)
    for f in sorted((src / "image_data").iterdir()):
        ts = f.stem
        for sub, suffix in (("image_data", ".png"), ("dense_depth", ".png"), ("calib", ".txt")):
            shutil.copyfile(src / sub / (ts + suffix), seq / sub / (ts + suffix))
        (seq / "gt_image" / (ts + "_fillcolor.png")).write_bytes(gt_png)
    SIG_DS = "{cases}/ds_signal"
    sig_infer = ["{bin}", "infer", "--model", "geometric", "--size", "320x160", "--data", ORFD_EXAMPLES, "--out",
                 "{scratch}/out"]
    sig_eval = ["{bin}", "eval", "--model", "geometric", "--size", "320x160", "--data", SIG_DS, "--json",
                "{scratch}/eval.json", "--masks", "{scratch}/masks"]
    for id, argv, sig, trig, note in [
        ("infer_sigint_first_file", sig_infer, "SIGINT", {"file_under": "{scratch}/out"},
         "SIGINT as soon as the first output file appears (while a picture of 1280x720 frames is written)"),
        ("infer_sigterm_first_file", sig_infer, "SIGTERM", {"file_under": "{scratch}/out"}, "the same with SIGTERM"),
        ("infer_sigint_after_frame", sig_infer, "SIGINT", {"output": r"infer 2/6"}, "SIGINT after the second frame"),
        ("infer_sigint_early", sig_infer, "SIGINT", {"caught": 10, "delay": 0.05},
         "SIGINT 50 ms after the handler is installed (start-up, before the first frame)"),
        ("eval_sigint_first_file", sig_eval, "SIGINT", {"file_under": "{scratch}/masks"},
         "eval --masks --json: SIGINT at the first mask file"),
        ("eval_sigterm_after_frame", sig_eval, "SIGTERM", {"output": r"eval 3/6"}, "eval: SIGTERM after frame 3"),
        ("convert_sigint_while_writing", convert(B1ST)[0], "SIGINT", {"file_under": "{scratch}"},
         "convert: SIGINT as soon as the 57 MB output (or its temporary) appears (own case)"),
        ("net_sigterm_while_loading", net(B1ST, RGB, SN, device=None)[0], "SIGTERM", {"caught": 10, "delay": 0.3},
         "net on the device: SIGTERM 0.3 s after start-up (loading / recording; own case, the issue names infer/eval)"),
    ]:
        code = 130 if sig == "SIGINT" else 143
        s.add("signal." + id, "signal", argv, expect_exit=[code], signal={"name": sig, "trigger": trig}, timeout=60,
              note=note + ": must exit %d, no partial file under a final name" % code)
    # The grace period: a first SIGTERM during work that does not poll for it (making and writing
    # SNE-RoadSeg's 201M random weights: 2.6 s after a signal at 0.3 s, 2026-12-24) ends the
    # process once the grace is over (1 s here), not at the work's end; a Kubernetes pod is killed
    # 30 s after its SIGTERM, and the default grace is 20 s.
    big = "{scratch}/sne_roadseg.safetensors"
    s.add("signal.random_weights_sigterm_grace", "signal",
          ["{bin}", "random-weights", "--model", "sne-roadseg", "--out", big], expect_exit=[143],
          signal={"name": "SIGTERM", "trigger": {"caught": 10, "delay": 0.3}, "exit_within_s": 2.0},
          env={"OFFNET_STOP_GRACE_S": "1"}, timeout=120, stderr_has=["grace"], absent=[big], rss_cap_mb=3000,
          note="SIGTERM 0.3 s into random-weights sne-roadseg with a 1 s grace: exit 143 within 2 s, no file")


def re_escape(s):
    import re
    return re.escape(s)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output folder (emptied first)")
    ap.add_argument("--no-torch", action="store_true", help="do not use torch: its cases become SKIP")
    args = ap.parse_args()
    out = Path(args.out).resolve()
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    s = Suite(out)
    build(s, not args.no_torch)
    with open(out / "cases.json", "w") as f:
        json.dump({"version": 1, "generator": "tests/hostile/make_cases.py", "cases": s.cases}, f, indent=1)
    classes = {}
    for c in s.cases:
        classes[c["class"]] = classes.get(c["class"], 0) + 1
    print("make_cases: %d cases in %s (%s)" % (len(s.cases), out, ", ".join("%s %d" % kv for kv in sorted(classes.items()))))


if __name__ == "__main__":
    main()
