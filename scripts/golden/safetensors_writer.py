"""Minimal safetensors writer (F32 / I64 only), written independently of the C++ reader so that
tests can compare the two. Format: u64 LE header length, JSON header, raw little-endian data."""
import json
import struct

import numpy as np

_DTYPES = {np.dtype("float32"): "F32", np.dtype("int64"): "I64"}


def write_safetensors(path, entries):
    """entries: mapping name -> torch.Tensor (float32 or int64)."""
    header, blobs, offset = {}, [], 0
    for name, t in entries.items():
        a = t.detach().cpu().contiguous().numpy()
        if a.dtype not in _DTYPES:
            raise ValueError(f"{name}: dtype {a.dtype} not supported by this writer")
        raw = a.astype(a.dtype.newbyteorder("<")).tobytes()
        header[name] = {"dtype": _DTYPES[a.dtype], "shape": list(a.shape),
                        "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    text = json.dumps(header).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)
