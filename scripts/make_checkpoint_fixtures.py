#!/usr/bin/env python3
"""Writes the small checkpoint fixtures of tests/test_checkpoint.cpp into OUT_DIR.

good.pth covers what the loader must get right (strided views, storage offsets, shared storages,
0-dim and empty tensors, int64 entries, a Parameter, enough entries for LONG_BINPUT and BININT2);
good_expected.safetensors holds the same entries, written independently of torch and of the C++
code, for the value comparison. The other files are damaged or hostile on purpose; each one must
give a clear offnet::Error.

Usage: /usr/bin/python3 scripts/make_checkpoint_fixtures.py OUT_DIR
"""
import collections
import os
import pickle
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

    open(os.path.join(out, "legacy.pth"), "wb").write(b"\x80\x02\x8a\x0al\xfc\x9cF\xf9 j\xa8P\x19.")
    print("wrote fixtures to", out)


if __name__ == "__main__":
    main()
