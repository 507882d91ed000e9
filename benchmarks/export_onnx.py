#!/usr/bin/env python3
"""Writes a seeded random model as OUT/weights.pth (torch.save of the state_dict, what
`offnet bench --weights` reads) and OUT/<model>.onnx (torch.onnx.export, opset 14, inputs rgb
1x3xHxW and `second`: normals 1x3xHxW or depth 1x1xHxW), for benchmarks/ort_compare.sh.
--model: offnet-b1..b5 (scripts/torch_models/torch_offnet.py), sne-roadseg or roadseg-depth
(scripts/torch_models/torch_sne_roadseg.py), fusenet (scripts/torch_models/torch_fusenet.py)."""
import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts", "torch_models"))

ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
ap.add_argument("--model", default="offnet-b2")
ap.add_argument("--width", type=int, default=1280)
ap.add_argument("--height", type=int, default=704)
a = ap.parse_args()
os.makedirs(a.out, exist_ok=True)
channels = 3
if a.model.startswith("offnet-"):
    import torch_offnet  # noqa: E402
    m = torch_offnet.build_offnet(a.model[len("offnet-"):])
    torch_offnet.randomize_(m, seed=0)
elif a.model in ("sne-roadseg", "roadseg-depth"):
    import torch_sne_roadseg  # noqa: E402
    m = torch_sne_roadseg.build_roadseg(use_sne=a.model == "sne-roadseg")
    torch_sne_roadseg.randomize_roadseg_(m, seed=0)
    channels = 3 if a.model == "sne-roadseg" else 1
elif a.model == "fusenet":
    import torch_fusenet  # noqa: E402
    m = torch_fusenet.build_fusenet(2)
    torch_fusenet.randomize_fusenet_(m, seed=0)
    channels = 1

    class ScatterUnpool(torch.nn.Module):
        # torch 1.13 cannot export max_unpool2d; the same op as a scatter into a zero map
        # (ONNX ScatterElements), with PyTorch's per-plane flat indices.
        def forward(self, y, idx, output_size=None):
            n, c, h, w = y.shape
            oh, ow = (2 * h, 2 * w) if output_size is None else tuple(output_size)
            out = torch.zeros(n, c, oh * ow, dtype=y.dtype)
            return out.scatter(2, idx.reshape(n, c, -1), y.reshape(n, c, -1)).reshape(n, c, oh, ow)

    m.unpool = ScatterUnpool()
else:
    sys.exit(f"unknown --model {a.model!r}: offnet-b1..b5, sne-roadseg, roadseg-depth or fusenet")
m.eval()
torch.save(m.state_dict(), os.path.join(a.out, "weights.pth"))
rgb = torch.rand(1, 3, a.height, a.width)
second = torch.rand(1, channels, a.height, a.width) * 2 - 1
torch.onnx.export(m, (rgb, second), os.path.join(a.out, a.model + ".onnx"), opset_version=14,
                  input_names=["rgb", "second"], output_names=["logits"])
print("wrote", a.out)
