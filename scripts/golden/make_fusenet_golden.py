#!/usr/bin/env python3
"""Golden data for the FuseNet engine: a seeded random FuseNet-SF5, inputs, and its outputs.

    /usr/bin/python3 scripts/golden/make_fusenet_golden.py --out DIR --seed S [--labels 2] \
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
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "torch_models"))  # the models
from golden_common import get_weights, input_generator, parse_sizes, save, size_dir  # noqa: E402
from torch_fusenet import (build_fusenet, check_state_dict_matches_spec, logit_stats,  # noqa: E402
                           make_inputs, pool_ties, randomize_fusenet_, window_offsets)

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
    sizes = parse_sizes(args.sizes, 16, "FuseNet's pools 1-4 and unpools need even maps")
    torch.set_num_threads(2)
    os.makedirs(args.out, exist_ok=True)

    with torch.no_grad():
        model = get_weights(args.out, f"{args.seed} {args.labels}", build_fusenet(args.labels),
                            lambda m: randomize_fusenet_(m, seed=args.seed, verbose=True),
                            check_state_dict_matches_spec, args.legacy, args.safetensors)
        for w, h in sizes:
            d = size_dir(args.out, w, h)
            g = input_generator(args.seed, w, h)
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
