#!/usr/bin/env python3
"""Writes the small checkpoint fixtures of tests/test_checkpoint.cpp into OUT_DIR.

good.pth covers what the loader must get right (strided views, storage offsets, shared storages,
0-dim and empty tensors, int64 entries, a Parameter, enough entries for LONG_BINPUT and BININT2);
good_expected.safetensors holds the same entries, written independently of torch and of the C++
code, for the value comparison. legacy_good.pth holds them again in the legacy (non-zip) torch.save
format (its storage keys renumbered, so that the bytes do not depend on memory addresses). The
other files are damaged or hostile on purpose; each one must give a clear offnet::Error.

Usage: /usr/bin/python3 scripts/golden/make_checkpoint_fixtures.py OUT_DIR
"""
import collections
import io
import os
import pickle
import pickletools
import struct
import sys
import zipfile

import numpy as np
import torch

from safetensors_writer import write_safetensors


def good_state_dict():
    g = torch.Generator().manual_seed(1234)
    base = torch.rand(3, 4, generator=g)
    sd = collections.OrderedDict()
    sd["w"] = base                       # contiguous
    sd["wt"] = base.t()                  # non-contiguous view of the same storage
    sd["sub"] = base[1:, 2:]             # storage offset 6, strides (4, 1)
    sd["col"] = base[:, 1]               # offset 1, stride 4
    sd["p"] = torch.nn.Parameter(torch.rand(5, generator=g))
    sd["scalar"] = torch.tensor(2.5)     # 0-dim float
    sd["empty"] = torch.zeros(0, 4)      # no elements
    sd["n.num_batches_tracked"] = torch.tensor(123456789012, dtype=torch.int64)  # 0-dim int64
    sd["ids"] = torch.tensor([-3, 0, 7], dtype=torch.int64)
    sd["wide"] = torch.rand(2, 300, generator=g)  # sizes > 255 use BININT2
    sd["perm"] = torch.rand(2, 3, 4, generator=g).permute(2, 0, 1)  # rank-3 non-contiguous
    for i in range(70):                  # > 256 memo slots: LONG_BINPUT / LONG_BINGET
        sd[f"many.{i}.weight"] = torch.full((2,), float(i))
    return sd


def zip_entries(path):
    with zipfile.ZipFile(path) as z:
        return [(n, z.read(n)) for n in z.namelist()]


def write_zip(path, entries):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        for n, data in entries:
            z.writestr(zipfile.ZipInfo(n, date_time=(2022, 1, 1, 0, 0, 0)), data)  # reproducible bytes


def legacy_bytes(obj, **kwargs):
    f = io.BytesIO()
    torch.save(obj, f, _use_new_zipfile_serialization=False, **kwargs)
    return f.getvalue()


def pickle_end(raw, start):
    """Offset just past the STOP of the pickle that starts at `start`."""
    f = io.BytesIO(raw)
    f.seek(start)
    for _ in pickletools.genops(f):
        pass
    return f.tell()


def rename_strings(data, names):
    """Re-encodes the str opcodes of a pickle whose value is in `names`, fixing the lengths of the
    strings and of the frames (protocol 4) around them."""
    ops = list(pickletools.genops(data))
    out, frame = bytearray(), None  # frame: offset in out of the current FRAME's length field
    for i, (op, arg, p) in enumerate(ops):
        end = ops[i + 1][2] if i + 1 < len(ops) else len(data)
        if op.name == "FRAME":
            if frame is not None:
                out[frame:frame + 8] = struct.pack("<Q", len(out) - frame - 8)
            frame = len(out) + 1
        if op.name in ("BINUNICODE", "SHORT_BINUNICODE") and arg in names:
            s = names[arg].encode()
            out += b"X" + struct.pack("<I", len(s)) + s if op.name == "BINUNICODE" else b"\x8c" + bytes([len(s)]) + s
        else:
            out += data[p:end]
    if frame is not None:
        out[frame:frame + 8] = struct.pack("<Q", len(out) - frame - 8)
    return bytes(out)


def storage_element_sizes(obj_pickle):
    """Storage key -> element size, from the persistent ids of a legacy object pickle."""
    sizes = {}

    class Unpickler(pickle.Unpickler):
        def find_class(self, module, name):
            if module == "torch._utils":  # no tensors needed: only the ids are of interest
                return lambda *args: None
            return super().find_class(module, name)

        def persistent_load(self, pid):
            sizes[pid[2]] = pid[1](0).element_size()

    Unpickler(io.BytesIO(obj_pickle)).load()
    return sizes


class Legacy:
    """A legacy torch.save file split into its parts: header (magic, protocol version and sys_info
    pickles), the object pickle, the storage keys and each storage's bytes (after its count)."""

    def __init__(self, raw):
        pos = 0
        for _ in range(3):
            pos = pickle_end(raw, pos)
        self.header, end = raw[:pos], pickle_end(raw, pos)
        self.obj = raw[pos:end]
        self.keys = pickle.loads(raw[end:pickle_end(raw, end)])
        pos = pickle_end(raw, end)
        sizes = storage_element_sizes(self.obj)
        self.counts, self.data = {}, {}
        for k in self.keys:
            n = struct.unpack("<q", raw[pos:pos + 8])[0]
            self.counts[k], self.data[k] = n, raw[pos + 8:pos + 8 + n * sizes[k]]
            pos += 8 + len(self.data[k])
        assert pos == len(raw)

    def count_ops(self, key):
        """Positions in the object pickle of the element count (the int opcode after the key) in
        each persistent id of storage `key`."""
        ops = list(pickletools.genops(self.obj))
        return [next(o for o in ops[i + 1:] if o[0].name.startswith("BININT"))[2]
                for i, (op, arg, _) in enumerate(ops) if op.name == "BINUNICODE" and arg == key]

    def renumber(self):
        """Storage keys are memory addresses: rename them 0, 1, ... in order of first use, as the
        zip format does, and list them in that order."""
        order = []
        for op, arg, _ in pickletools.genops(self.obj):
            if op.name.endswith("BINUNICODE") and arg in self.keys and arg not in order:
                order.append(arg)
        assert sorted(order) == sorted(self.keys)
        names = {k: str(i) for i, k in enumerate(order)}
        self.obj = rename_strings(self.obj, names)
        self.keys = [names[k] for k in order]
        self.counts = {names[k]: n for k, n in self.counts.items()}
        self.data = {names[k]: d for k, d in self.data.items()}
        return self

    def bytes(self, keys=None, trailer=b""):
        keys = self.keys if keys is None else keys
        out = self.header + self.obj + pickle.dumps(keys, protocol=self.header[1])
        for k in keys:
            out += struct.pack("<q", self.counts.get(k, 0)) + self.data.get(k, b"")
        return out + trailer


def write_legacy_fixtures(out, sd, wrapped):
    def write(name, data):
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)

    good = Legacy(legacy_bytes(sd)).renumber()
    raw = good.bytes()
    assert torch.load(io.BytesIO(raw)).keys() == sd.keys()
    write("legacy_good.pth", raw)
    write("legacy_wrapped.pth", Legacy(legacy_bytes({"epoch": 7, "state_dict": wrapped})).renumber().bytes())
    write("legacy_protocol4.pth", Legacy(legacy_bytes(sd, pickle_protocol=4)).renumber().bytes())
    f64 = collections.OrderedDict(a=torch.ones(2), **{"bad.weight": torch.ones(2, 2, dtype=torch.float64)})
    write("legacy_float64.pth", Legacy(legacy_bytes(f64)).renumber().bytes())

    # legacy_small.pth and the damaged files hold the first 9 entries only (views, scalars, int64s),
    # to stay small.
    good = Legacy(legacy_bytes(collections.OrderedDict(list(sd.items())[:9]))).renumber()
    raw = good.bytes()
    write("legacy_small.pth", raw)

    # Cut inside the object pickle, and 4 bytes into the data of the first storage that has data.
    obj_start = len(good.header)
    write("legacy_mid_pickle.pth", raw[: obj_start + len(good.obj) // 2])
    data_start = len(raw) - sum(8 + len(d) for d in good.data.values())
    for k in good.keys:
        data_start += 8
        if good.data[k]:
            break
        data_start += len(good.data[k])
    write("legacy_truncated_storage.pth", raw[: data_start + 4])

    # The storage of w/wt/sub/col (the only one of 12 elements) declared and stored as 5 floats:
    # consistent, but 'w' needs 12.
    key = next(k for k in good.keys if good.counts[k] == 12)
    short = Legacy(raw)
    obj = bytearray(short.obj)
    counts = short.count_ops(key)
    assert len(counts) == 4  # w, wt, sub, col
    for p in counts:
        assert obj[p:p + 2] == b"K\x0c"  # BININT1 12
        obj[p + 1] = 5
    short.obj = bytes(obj)
    short.counts[key], short.data[key] = 5, short.data[key][:20]
    write("legacy_short_storage.pth", short.bytes())
    # Only the count in the data section says 5: it disagrees with the pickle.
    mismatch = Legacy(raw)
    mismatch.counts[key], mismatch.data[key] = 5, mismatch.data[key][:20]
    write("legacy_count_mismatch.pth", mismatch.bytes())

    # The key list: one storage missing (with its data), one that no tensor uses.
    write("legacy_missing_key.pth", good.bytes(keys=good.keys[:-1]))
    write("legacy_extra_key.pth", good.bytes(keys=good.keys + ["99999"]))
    write("legacy_trailing.pth", good.bytes(trailer=b"garbage!"))

    # sys_info says big-endian.
    info_start = pickle_end(raw, pickle_end(raw, 0))
    ops = list(pickletools.genops(raw[info_start:len(good.header)]))
    flag = next(ops[i + 2][2] for i, o in enumerate(ops) if o[1] == "little_endian")
    header = bytearray(good.header)
    assert header[info_start + flag] == 0x88  # NEWTRUE
    header[info_start + flag] = 0x89
    big = Legacy(raw)
    big.header = bytes(header)
    write("legacy_big_endian.pth", big.bytes())

    # view_metadata (torch < 0.4): the None after the first persistent id's count becomes (key, 0, 12).
    view = Legacy(raw)
    none_pos = view.count_ops(key)[0] + 2
    assert view.obj[none_pos:none_pos + 1] == b"N"
    view_md = b"(X" + struct.pack("<I", len(key)) + key.encode() + b"K\x00K\x0ct"
    view.obj = view.obj[:none_pos] + view_md + view.obj[none_pos + 1:]
    write("legacy_view.pth", view.bytes())

    # os.system("echo pwned") as the object pickle, after a real header.
    evil = b"\x80\x02cos\nsystem\nq\x00X\x0a\x00\x00\x00echo pwnedq\x01\x85q\x02Rq\x03."
    write("legacy_evil_global.pth", good.header + evil + pickle.dumps([], protocol=2))


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    torch.set_num_threads(2)
    sd = good_state_dict()

    good = os.path.join(out, "good.pth")
    torch.save(sd, good)
    write_safetensors(os.path.join(out, "good_expected.safetensors"), sd)
    np.save(os.path.join(out, "good_wt.npy"), sd["wt"].contiguous().numpy())

    wrapped = collections.OrderedDict(("module." + k, v) for k, v in sd.items())
    torch.save({"epoch": 7, "best_f": 0.903, "state_dict": wrapped}, os.path.join(out, "wrapped.pth"))

    torch.save(collections.OrderedDict(a=torch.ones(2), **{"bad.weight": torch.ones(2, 2, dtype=torch.float64)}),
               os.path.join(out, "float64.pth"))

    torch.manual_seed(0)
    torch.save(torch.nn.Linear(2, 2), os.path.join(out, "whole_module.pth"))

    raw = open(good, "rb").read()
    open(os.path.join(out, "truncated.pth"), "wb").write(raw[: len(raw) * 6 // 10])

    entries = zip_entries(good)
    folder = entries[0][0].split("/")[0]
    write_zip(os.path.join(out, "no_pickle.pth"), [e for e in entries if not e[0].endswith("data.pkl")])

    # The storage of w/wt/sub/col cut to 5 floats: 'w' needs 12.
    key = next(n for n, _ in entries if n.startswith(folder + "/data/"))
    write_zip(os.path.join(out, "short_storage.pth"),
              [(n, d[:20] if n == key else d) for n, d in entries])

    # Hand-written protocol-2 pickle: os.system("echo pwned") via GLOBAL + REDUCE.
    evil = b"\x80\x02cos\nsystem\nq\x00X\x0a\x00\x00\x00echo pwnedq\x01\x85q\x02Rq\x03."
    write_zip(os.path.join(out, "evil_global.pth"), [("archive/data.pkl", evil), ("archive/version", b"3\n")])

    # Protocol 4 from the real pickler: builtins.eval via STACK_GLOBAL.
    class Evil:
        def __reduce__(self):
            return (eval, ("1+1",))
    evil4 = pickle.dumps({"x": Evil()}, protocol=4)
    write_zip(os.path.join(out, "evil_stack_global.pth"), [("archive/data.pkl", evil4)])

    # Hostile shapes of the object graph: a list containing itself, and 20000 nested lists.
    cyclic = b"\x80\x02}q\x00X\x01\x00\x00\x00x]q\x01h\x01as."
    write_zip(os.path.join(out, "cyclic.pth"), [("archive/data.pkl", cyclic)])
    n = 20000
    deep = b"\x80\x02}X\x01\x00\x00\x00x" + b"]" * n + b"a" * (n - 1) + b"s."
    write_zip(os.path.join(out, "deep.pth"), [("archive/data.pkl", deep)])

    # Views that address elements twice: 652-ish bytes that would expand to gigabytes.
    torch.save(collections.OrderedDict(w=torch.zeros(1).expand(1000, 1000)), os.path.join(out, "stride0.pth"))
    torch.save(collections.OrderedDict(w=torch.arange(8.0).as_strided((4, 4), (1, 1))),
               os.path.join(out, "overlapping_view.pth"))
    # One 64 KiB storage named by 1100 entries (70 MiB of copies): tied weights beyond any real
    # checkpoint's (the reader allows 64 MiB of aliasing).
    tied = torch.zeros(16, 1024)
    torch.save(collections.OrderedDict((f"t{i}", tied) for i in range(1100)), os.path.join(out, "tied_flood.pth"))
    # A NaN and an inf weight: damaged files that would give a constant map.
    torch.save(collections.OrderedDict(a=torch.ones(2), w=torch.tensor([[1.0, 2.0], [float("nan"), 4.0]])),
               os.path.join(out, "nan_weight.pth"))
    torch.save(collections.OrderedDict(w=torch.tensor([1.0, float("-inf")])), os.path.join(out, "inf_weight.pth"))

    # Only the magic-number pickle of a legacy file: truncated right after it.
    open(os.path.join(out, "legacy.pth"), "wb").write(b"\x80\x02\x8a\x0al\xfc\x9cF\xf9 j\xa8P\x19.")
    write_legacy_fixtures(out, sd, wrapped)
    print("wrote fixtures to", out)


if __name__ == "__main__":
    main()
