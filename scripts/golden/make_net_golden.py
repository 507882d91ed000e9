#!/usr/bin/env python3
"""Golden data for the OFF-Net engine: a seeded random model, inputs, and its outputs.

    /usr/bin/python3 scripts/golden/make_net_golden.py --variant b1 --height 64 --width 96 --seed 0 \
        --out DIR [--stages] [--safetensors] [--damage KIND]

Writes DIR/weights.pth (torch.save(model.state_dict())), DIR/rgb.npy and DIR/sn.npy (1x3xHxW
float32; rgb in [0, 1], sn unit normals in [-1, 1]; for b2-depth sn.npy is the 1x1xHxW depth in
[0, 1]), DIR/logits.npy (1x2xH/4xW/4). --stages adds
c1.npy..c4.npy (1xCxhxw) and the other intermediate maps (stage1_rgb, stage1_sn, stage2_input,
head_fused). --safetensors also writes DIR/weights.safetensors (same entries). --damage writes a
deliberately broken weights.pth for loader/validation tests (outputs are then not written):
  missing      drop a used entry (block1.0.attn.q.weight)
  extra        add an unexpected entry (decoder.extra.weight)
  wrong_shape  give head.linear_c3.proj.weight the shape 256x321
  float64      store cam.fc.weight as float64
"""
import argparse
import collections
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "torch_models"))  # the models
from safetensors_writer import write_safetensors  # noqa: E402
from torch_offnet import build_offnet, parse_variant, randomize_  # noqa: E402


def damage(sd, kind):
    sd = collections.OrderedDict(sd)
    if kind == "missing":
        del sd["block1.0.attn.q.weight"]
    elif kind == "extra":
        sd["decoder.extra.weight"] = torch.ones(3)
    elif kind == "wrong_shape":
        sd["head.linear_c3.proj.weight"] = torch.zeros(256, 321)
    elif kind == "float64":
        sd["cam.fc.weight"] = sd["cam.fc.weight"].double()
    else:
        raise SystemExit(f"unknown --damage {kind!r}")
    return sd


def save(out, name, t):
    np.save(os.path.join(out, name + ".npy"), t.detach().contiguous().numpy().astype(np.float32))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variant", default="b1",
                    help="b1..b5, or an ablation variant of one (torch_offnet.py): b2-s1, b2-s2, b2-s3, b2-sum, "
                         "b2-depth")
    ap.add_argument("--height", type=int, default=64)
    ap.add_argument("--width", type=int, default=96)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--stages", action="store_true")
    ap.add_argument("--safetensors", action="store_true")
    ap.add_argument("--damage", choices=["missing", "extra", "wrong_shape", "float64"])
    args = ap.parse_args()
    if args.height % 32 or args.width % 32:
        raise SystemExit("--height and --width must be multiples of 32")
    parse_variant(args.variant)  # a clear error for an unknown name
    torch.set_num_threads(2)
    os.makedirs(args.out, exist_ok=True)

    model = randomize_(build_offnet(args.variant), seed=args.seed).eval()
    sd = model.state_dict()
    if args.damage:
        torch.save(damage(sd, args.damage), os.path.join(args.out, "weights.pth"))
        return
    torch.save(sd, os.path.join(args.out, "weights.pth"))
    if args.safetensors:
        write_safetensors(os.path.join(args.out, "weights.safetensors"), sd)

    g = torch.Generator().manual_seed(args.seed + 1)
    shape = (1, 3, args.height, args.width)
    rgb = torch.rand(shape, generator=g)
    if parse_variant(args.variant)[3]:  # the depth stream: 1 x 1 x H x W in [0, 1] (depth PNG / 65535)
        sn = torch.rand((1, 1, args.height, args.width), generator=g)
    else:
        sn = torch.randn(shape, generator=g)
        sn = sn / sn.norm(dim=1, keepdim=True).clamp_min(1e-6)
    with torch.no_grad():
        logits, feats = model(rgb, sn, return_features=True)
    save(args.out, "rgb", rgb)
    save(args.out, "sn", sn)
    save(args.out, "logits", logits)
    if args.stages:
        for name in ["c1", "c2", "c3", "c4", "stage1_rgb", "stage1_sn", "stage2_input", "head_fused"]:
            if name in feats:  # an ablation variant of fewer stages has no c(N+1)..c4
                save(args.out, name, feats[name])


if __name__ == "__main__":
    main()
