#!/usr/bin/env python3
"""Writes the small hand-made seeds under fuzz/corpus/<target>/: the shapes of input the test
fixtures lack (pickle protocol 4 framing, strided views, a big-endian zip, JSON escapes, ...).
scripts/ci/fuzz.sh adds the fixtures themselves at run time. Needs only the standard library (no
torch: the pickles name torch's globals through stand-in modules). Rerun after changing it."""
import collections
import io
import os
import pickle
import struct
import sys
import types
import zipfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def write(target, name, data):
    os.makedirs(os.path.join(ROOT, target), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    assert len(data) < 64 * 1024, name
    with open(os.path.join(ROOT, target, name), "wb") as f:
        f.write(data)


# ---- stand-ins for the torch globals a state_dict pickle names --------------------------------
torch_mod = types.ModuleType("torch")
utils_mod = types.ModuleType("torch._utils")
sys.modules["torch"], sys.modules["torch._utils"] = torch_mod, utils_mod


def _rebuild_tensor_v2(*args):
    raise NotImplementedError


_rebuild_tensor_v2.__module__ = "torch._utils"
utils_mod._rebuild_tensor_v2 = _rebuild_tensor_v2
for storage_name in ("FloatStorage", "LongStorage"):
    cls = type(storage_name, (), {"__module__": "torch"})
    setattr(torch_mod, storage_name, cls)


class Storage:
    def __init__(self, key, type_name, numel):
        self.key, self.type, self.numel = key, getattr(torch_mod, type_name), numel


class Tensor:
    def __init__(self, storage, offset, size, stride):
        self.args = (storage, offset, tuple(size), tuple(stride), False, collections.OrderedDict())

    def __reduce__(self):
        return (_rebuild_tensor_v2, self.args)


def state_pickle(state, protocol, legacy=False):
    class Pickler(pickle.Pickler):
        def persistent_id(self, obj):
            if not isinstance(obj, Storage):
                return None
            pid = ("storage", obj.type, obj.key, "cpu", obj.numel)
            return pid + (None,) if legacy else pid

    out = io.BytesIO()
    Pickler(out, protocol=protocol).dump(state)
    return out.getvalue()


w = Storage("0", "FloatStorage", 12)
n = Storage("1", "LongStorage", 1)
strided = collections.OrderedDict(
    [("w", Tensor(w, 0, [3, 4], [4, 1])),
     ("wt", Tensor(w, 1, [2, 3], [1, 4])),          # a transposed, offset view of the same storage
     ("expanded", Tensor(w, 0, [4, 3], [0, 1])),    # overlapping strides (expand)
     ("bn.num_batches_tracked", Tensor(n, 0, [], []))])
write("pickle", "p2_strided_views.pkl", state_pickle(strided, 2))
write("pickle", "p4_framed_views.pkl", state_pickle(strided, 4))
write("pickle", "p5_wrapped_module.pkl",
      state_pickle({"epoch": 3, "state_dict": collections.OrderedDict(
          [("module.conv.weight", Tensor(w, 0, [12], [1]))])}, 5))

# Legacy torch.save layout: magic, protocol version, sys_info, object, storage keys, storages.
legacy = b"".join([
    pickle.dumps(0x1950A86A20F9469CFC6C, protocol=2),
    pickle.dumps(1001, protocol=2),
    pickle.dumps({"protocol_version": 1001, "little_endian": True,
                  "type_sizes": {"short": 2, "int": 4, "long": 4}}, protocol=2),
    state_pickle(strided, 2, legacy=True),
    pickle.dumps(["0", "1"], protocol=2),
    struct.pack("<q", 12), struct.pack("<12f", *range(12)),
    struct.pack("<q", 1), struct.pack("<q", 7)])
write("torch_legacy", "strided_views.pth", legacy)


def torch_zip(entries):
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        for name, data in entries:
            z.writestr(zipfile.ZipInfo(name, (1980, 1, 1, 0, 0, 0)), data)
    return out.getvalue()


storages = [("ck/data/0", struct.pack(">12f", *range(12))), ("ck/data/1", struct.pack(">q", 7))]
write("torch_zip", "byteorder_big.pth",
      torch_zip([("ck/data.pkl", state_pickle(strided, 2)), ("ck/byteorder", "big")] + storages))
write("torch_zip", "protocol4_little.pth",
      torch_zip([("ck/data.pkl", state_pickle(strided, 4)), ("ck/byteorder", "little"),
                 ("ck/data/0", struct.pack("<12f", *range(12))), ("ck/data/1", struct.pack("<q", 7)),
                 ("ck/version", "3\n")]))


# ---- safetensors and JSON ------------------------------------------------------------------------
def safetensors(header, data):
    text = header.encode()
    return struct.pack("<Q", len(text)) + text + data


write("safetensors", "f32_i64_empty.safetensors", safetensors(
    '{"__metadata__":{"format":"pt"},"a":{"dtype":"F32","shape":[2,2],"data_offsets":[0,16]},'
    '"n":{"dtype":"I64","shape":[],"data_offsets":[16,24]},'
    '"e":{"dtype":"F32","shape":[0,3],"data_offsets":[24,24]}}',
    struct.pack("<4fq", 1, 2, 3, 4, 5)))
write("safetensors", "metadata_only.safetensors", safetensors('{"__metadata__":{"format":"pt","k":"v"}}', b""))
# As save_safetensors writes it: header padded with spaces to keep the data 8-byte aligned.
write("safetensors", "padded_two_i64.safetensors", safetensors(
    '{"__metadata__":{"format":"pt"},"b":{"dtype":"I64","shape":[1],"data_offsets":[8,16]},'
    '"a":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}}   ', struct.pack("<2q", -1, 2 ** 62)))
write("json", "escapes.json", r'{"k\u00e9y":"a\"b\\c\/\b\f\n\r\t\ud83d\ude00","":[]}')
write("json", "numbers.json", "[0,-0,1.5e-3,2E+8,-9223372036854775808,9223372036854775807,"
      "9223372036854775808,1e400,0.000001]")
write("json", "nested.json", ' {"a" : [ {"b": [true, false, null]}, {} , [[[]]] ] }\n')

# ---- npy -----------------------------------------------------------------------------------------
def npy(header, data, version=1):
    prefix = 10 if version == 1 else 12  # magic, version, u16 or u32 header length
    header += " " * ((64 - (prefix + len(header) + 1) % 64) % 64) + "\n"
    length = struct.pack("<H", len(header)) if version == 1 else struct.pack("<I", len(header))
    return b"\x93NUMPY" + bytes([version, 0]) + length + header.encode() + data


write("npy", "scalar.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (), }", struct.pack("<f", 1.5)))
write("npy", "empty.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (0, 4), }", b""))
write("npy", "v2_2x3.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }",
                               struct.pack("<6f", *range(6)), version=2))
write("npy", "v3_key_order.npy", npy("{'shape': (3,), 'fortran_order': False, 'descr': '<f4'}",
                                     struct.pack("<3f", 1, 2, 3), version=3))

# ---- calibration and LiDAR -------------------------------------------------------------------------
write("orfd_calib", "crlf_extra_keys.txt",
      "cam_K: 1000 0 640 0 1000 360 0 0 1\r\ncomment line\r\nextra: not numbers\r\n"
      "cam_RT: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\r\nlidar_R: 1 0 0 0 1 0 0 0 1\r\n"
      "lidar_T: 0.1 -0.2 1e-3\r\n\r\n")
write("kitti_calib", "road_layout_tabs.txt",
      "P0:\t7.2e+02 0 6.1e+02 0 0 7.2e+02 1.7e+02 0 0 0 1 0\n"
      "P2: 7.2e+02 0 6.1e+02 4.5e+01 0 7.2e+02 1.7e+02 -0.3 0 0 1 0.003\n"
      "R0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: 0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27\n"
      "Tr_imu_to_velo: 1 0 0 0 0 1 0 0 0 0 1 0\n")
nan, inf = float("nan"), float("inf")
# 80 bytes: whole records for both layouts (5 x 4 floats, 4 x 5 floats), with dropouts.
write("lidar_bin", "dropouts.bin",
      struct.pack("<20f", 1, 2, 3, 0.5, nan, 0, 0, 0, 4, 5, inf, 1, -1, -2, -3, 0, 7, 8, 9, 0))
