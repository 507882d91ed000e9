#!/usr/bin/env python3
"""Writes a seeded random OFF-Net (scripts/torch_offnet.py) as OUT/weights.pth (torch.save of the
state_dict, what `offnet bench --weights` reads) and OUT/offnet_<variant>.onnx (torch.onnx.export,
opset 14, 1x3xHxW inputs rgb and sn), for benchmarks/ort_compare.sh."""
import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import torch_offnet  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
ap.add_argument("--variant", default="b2")
ap.add_argument("--width", type=int, default=1280)
ap.add_argument("--height", type=int, default=704)
a = ap.parse_args()
os.makedirs(a.out, exist_ok=True)
m = torch_offnet.build_offnet(a.variant)
torch_offnet.randomize_(m, seed=0)
m.eval()
torch.save(m.state_dict(), os.path.join(a.out, "weights.pth"))
rgb = torch.rand(1, 3, a.height, a.width)
sn = torch.rand(1, 3, a.height, a.width) * 2 - 1
torch.onnx.export(m, (rgb, sn), os.path.join(a.out, "offnet_%s.onnx" % a.variant), opset_version=14,
                  input_names=["rgb", "sn"], output_names=["logits"])
print("wrote", a.out)
