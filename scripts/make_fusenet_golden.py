#!/usr/bin/env python3
"""Golden data for the FuseNet engine: a seeded random FuseNet-SF5, inputs, and its outputs.

    /usr/bin/python3 scripts/make_fusenet_golden.py --out DIR --seed S [--labels 2] \
        --sizes 96x64,176x112 [--features] [--legacy] [--safetensors]

Sizes are WIDTHxHEIGHT, multiples of 16 and >= 32 (pools 1-4 need even maps; H/16 may be odd).
The weights do not depend on the size, so they are made once: DIR/weights.pth (torch.save zip
format), --legacy adds DIR/weights_legacy.pth (pre-1.6 format, like the published PyTorch 0.4.1
checkpoints), --safetensors adds DIR/weights.safetensors. DIR/weights.seed records "SEED LABELS";
when it matches, weights.pth is loaded instead of being regenerated (177 MB). Per size, DIR/WxH/
gets rgb.npy (1x3xHxW in [0, 1)), another.npy (1x1xHxW sparse depth: ~10% of pixels in (0, 0.4],
the rest exactly 0), logits.npy (1xLxHxW raw logits), with --features one <name>.npy per map (d1..d5
depth blocks, f1..f5 fused blocks before pooling, p1..p5 pooled, dec5..dec2 decoder blocks) plus
id1..id5: the fused-stream pool indices as float32 window offsets dy*2+dx (0..3), shape 1xCxhxw;
finally an empty DIR/WxH/complete. Inputs are seeded from (S, W, H).
"""
import argparse
import glob
import os
import re
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from safetensors_writer import write_safetensors  # noqa: E402
from torch_fusenet import (build_fusenet, check_state_dict_matches_spec, logit_stats,  # noqa: E402
                           make_inputs, pool_ties, randomize_fusenet_, window_offsets)

EXTRAS = ("weights_legacy.pth", "weights.safetensors")


def parse_sizes(text):
    sizes = []
    for item in text.split(","):
        try:
            w, h = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise SystemExit(f"--sizes: {item!r} is not WIDTHxHEIGHT")
        if w < 32 or h < 32 or w % 16 or h % 16:
            raise SystemExit(f"--sizes: {item} must be multiples of 16 and >= 32 "
                             "(FuseNet's pools 1-4 and unpools need even maps)")
        sizes.append((w, h))
    return sizes


def atomic(path, write):
    """Write via a temporary name so an interrupted run never leaves a truncated file behind."""
    tmp = path + ".tmp"
    write(tmp)
    os.replace(tmp, path)


def get_weights(args):
    """Loads DIR/weights.pth when weights.seed matches, else builds, randomizes and saves it."""
    model = build_fusenet(args.labels)
    pth, seed_file = os.path.join(args.out, "weights.pth"), os.path.join(args.out, "weights.seed")
    tag = f"{args.seed} {args.labels}"
    t = time.time()
    if os.path.exists(pth) and os.path.exists(seed_file) and open(seed_file).read().strip() == tag:
        model.load_state_dict(torch.load(pth), strict=True)
        model.eval()
        print(f"reused {pth} (seed {args.seed}, {args.labels} labels) in {time.time() - t:.1f} s")
    else:
        # Anything made from older weights is stale now, per-size data included.
        sized = [d for d in glob.glob(os.path.join(args.out, "*x*"))
                 if re.fullmatch(r"\d+x\d+", os.path.basename(d))]
        for stale in [seed_file] + [os.path.join(args.out, e) for e in EXTRAS] + \
                [f for d in sized for f in glob.glob(os.path.join(d, "*.npy")) + [os.path.join(d, "complete")]]:
            if os.path.exists(stale):
                os.remove(stale)
        randomize_fusenet_(model, seed=args.seed, verbose=True)
        print(f"randomized in {time.time() - t:.1f} s")
        atomic(pth, lambda p: torch.save(model.state_dict(), p))
        with open(seed_file, "w") as fh:
            fh.write(tag + "\n")
    sd = model.state_dict()
    check_state_dict_matches_spec(sd)
    legacy, st = os.path.join(args.out, EXTRAS[0]), os.path.join(args.out, EXTRAS[1])
    if args.legacy and not os.path.exists(legacy):
        atomic(legacy, lambda p: torch.save(sd, p, _use_new_zipfile_serialization=False))
    if args.safetensors and not os.path.exists(st):
        atomic(st, lambda p: write_safetensors(p, sd))
    print(f"weights ready in {time.time() - t:.1f} s")
    return model


def save(d, name, t):
    np.save(os.path.join(d, name + ".npy"), t.detach().contiguous().numpy().astype(np.float32))


def describe(out, feats):
    """Activation sizes, how decisive the logits are, class balance, and pool1 tie windows."""
    stds = " ".join(f"{k}={feats[k].std():.3g}" for k in ("d1", "d5", "f1", "f3", "f5", "dec5", "dec3", "dec2"))
    margin, frac = logit_stats(out)
    zero, tie = pool_ties(feats["f1"])
    print(f"  std {stds} out={out.std():.3g}")
    print(f"  margin>2e-3 {(margin > 2e-3).float().mean():.4f}  margin median {margin.median():.3g} "
          f"min {margin.min():.3g} max {margin.max():.3g}  classes {' '.join(f'{x:.3f}' for x in frac)}")
    print(f"  pool1 windows: all-zero {zero:.4f}, max repeated {tie:.4f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--labels", type=int, default=2)
    ap.add_argument("--sizes", default="96x64,176x112", help="comma-separated WIDTHxHEIGHT")
    ap.add_argument("--features", action="store_true", help="also write every intermediate map and id1..id5")
    ap.add_argument("--legacy", action="store_true", help="also write weights_legacy.pth (pre-1.6 format)")
    ap.add_argument("--safetensors", action="store_true", help="also write weights.safetensors")
    args = ap.parse_args()
    if args.labels < 2:
        raise SystemExit("--labels must be >= 2")
    sizes = parse_sizes(args.sizes)
    torch.set_num_threads(2)
    os.makedirs(args.out, exist_ok=True)

    with torch.no_grad():
        model = get_weights(args)
        for w, h in sizes:
            d = os.path.join(args.out, f"{w}x{h}")
            os.makedirs(d, exist_ok=True)
            if os.path.exists(os.path.join(d, "complete")):
                os.remove(os.path.join(d, "complete"))
            g = torch.Generator().manual_seed((args.seed * 100_003 + w) * 100_003 + h)
            rgb, another = make_inputs(g, h, w)
            t = time.time()
            feats = model(rgb, another, return_features=True)
            out = feats.pop("out")
            dt = time.time() - t
            save(d, "rgb", rgb)
            save(d, "another", another)
            save(d, "logits", out)
            if args.features:
                for name, t_ in feats.items():
                    if name.startswith("id"):
                        # Offsets are relative to the pool input, the fused map f<k>.
                        t_ = window_offsets(t_, feats["f" + name[2:]].shape[-1])
                    save(d, name, t_)
            open(os.path.join(d, "complete"), "w").close()
            print(f"{w}x{h}: forward {dt:.2f} s, depth non-zero {(another > 0).float().mean():.3f}")
            describe(out, feats)


if __name__ == "__main__":
    main()
