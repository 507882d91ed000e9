#!/usr/bin/env python3
"""PyTorch 1.13 eager CPU baseline for `offnet bench --compare-torch`: loads the same weights
(torch .pth or safetensors) into our PyTorch definition of the model its entries name
(scripts/torch_models/torch_offnet.py or scripts/torch_models/torch_sne_roadseg.py) and times forward passes.
Prints one line `median_ms=<float>`."""
import argparse
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "torch_models"))  # the models
import torch_offnet  # noqa: E402


def load_state(path):
    with open(path, "rb") as f:
        magic = f.read(4)
    if magic == b"PK\x03\x04" or magic[:1] == b"\x80":  # zip, or the legacy pickle format
        return torch.load(path, map_location="cpu")
    import json
    import struct
    import numpy as np
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        data = f.read()
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        b, e = v["data_offsets"]
        dt = {"F32": np.float32, "I64": np.int64}[v["dtype"]]
        out[k] = torch.from_numpy(np.frombuffer(data[b:e], dtype=dt).reshape(v["shape"]).copy())
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", required=True)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=704)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    state = load_state(a.weights)
    channels = 3
    if "encoder_another_conv1.weight" in state:
        import torch_sne_roadseg
        channels = state["encoder_another_conv1.weight"].shape[1]
        model = torch_sne_roadseg.build_roadseg(use_sne=channels == 3)
    else:
        # The variant as the engine reads it off the entries (NetConfig): the stages with blocks,
        # the first encoder whose depths they are, then cam.fc and the depth stream.
        depths = [sum(1 for k in state if k.startswith(f"block{s}.") and k.endswith(".norm1.weight"))
                  for s in (1, 2, 3, 4)]
        stages = sum(1 for d in depths if d)
        encoder = next(e for e, d in torch_offnet.DEPTHS.items() if list(d[:stages]) == depths[:stages])
        suffix = ("-s%d" % stages if stages < 4 else "-sum" if "cam.fc.weight" not in state
                  else "-depth" if "patch_embed1_depth.proj.weight" in state else "")
        channels = 1 if suffix == "-depth" else 3
        model = torch_offnet.build_offnet(encoder + suffix)
    model.load_state_dict(state)
    model.eval()
    rgb = torch.rand(1, 3, a.height, a.width)
    sn = torch.rand(1, channels, a.height, a.width) * 2 - 1
    times = []
    with torch.no_grad():
        model(rgb, sn)  # warm-up
        for _ in range(a.rounds):
            t0 = time.perf_counter()
            model(rgb, sn)
            times.append((time.perf_counter() - t0) * 1000)
    print("median_ms=%.3f" % statistics.median(times))


if __name__ == "__main__":
    main()
