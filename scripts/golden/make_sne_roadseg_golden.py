#!/usr/bin/env python3
"""Golden data for the SNE-RoadSeg engine: a seeded random RoadSeg-152, inputs, and its outputs.

    /usr/bin/python3 scripts/golden/make_sne_roadseg_golden.py --out DIR --seed S [--variant sne|depth] \
        --sizes 96x64,64x96 [--features] [--legacy] [--safetensors]

Sizes are WIDTHxHEIGHT, multiples of 32. The weights do not depend on the size, so they are made
once: DIR/weights.pth (torch.save zip format), --legacy adds DIR/weights_legacy.pth (pre-1.6
format, like the published PyTorch 1.1 checkpoint), --safetensors adds DIR/weights.safetensors.
DIR/weights.seed records "SEED VARIANT"; when it matches, weights.pth is loaded instead of being
regenerated (805 MB). Per size, DIR/WxH/ gets rgb.npy (1x3xHxW in [0, 1]), another.npy (sne:
1x3xHxW unit normals with ny <= 0; depth: 1x1xHxW in [0, 0.3]), logits.npy (1x2xHxW, after the
final BN + ReLU), with --features one <name>.npy per intermediate map (x1_0 .. x1_4, rgb_stem,
another_layer4, ...), and finally an empty DIR/WxH/complete. Inputs are seeded from (S, W, H).
"""
import argparse
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "torch_models"))  # the models
from golden_common import get_weights, input_generator, parse_sizes, save, size_dir  # noqa: E402
from torch_sne_roadseg import (build_roadseg, check_state_dict_matches_spec, make_inputs,  # noqa: E402
                               randomize_roadseg_)

def describe(out, feats):
    """Activation sizes and how decisive the output is (BN + ReLU makes 0/0 ties)."""
    stds = " ".join(f"{k}={feats[k].std():.3g}" for k in ("x1_0", "x2_0", "x3_0", "x4_0", "x5_0", "x1_4"))
    c0, c1 = out[0, 0], out[0, 1]
    margin = (c1 - c0).abs()
    ties = ((c0 == 0) & (c1 == 0)).float().mean()
    cls1 = (out.argmax(1) == 1).float().mean()
    print(f"  std {stds} out={out.std():.3g}")
    print(f"  ties(0/0) {ties:.3f}  margin>2e-3 {(margin > 2e-3).float().mean():.3f}  "
          f"margin median {margin.median():.3g} max {margin.max():.3g}  class1 {cls1:.3f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--variant", default="sne", choices=["sne", "depth"])
    ap.add_argument("--sizes", default="96x64,64x96", help="comma-separated WIDTHxHEIGHT")
    ap.add_argument("--features", action="store_true", help="also write every intermediate map")
    ap.add_argument("--legacy", action="store_true", help="also write weights_legacy.pth (pre-1.6 format)")
    ap.add_argument("--safetensors", action="store_true", help="also write weights.safetensors")
    args = ap.parse_args()
    sizes = parse_sizes(args.sizes, 32, "RoadSeg's decoder needs it")
    torch.set_num_threads(2)
    os.makedirs(args.out, exist_ok=True)

    with torch.no_grad():
        model = get_weights(args.out, f"{args.seed} {args.variant}", build_roadseg(args.variant == "sne"),
                            lambda m: randomize_roadseg_(m, seed=args.seed, verbose=True),
                            lambda sd: check_state_dict_matches_spec(sd, use_sne=args.variant == "sne"),
                            args.legacy, args.safetensors)
        for w, h in sizes:
            d = size_dir(args.out, w, h)
            g = input_generator(args.seed, w, h)
            rgb, another = make_inputs(g, h, w, use_sne=args.variant == "sne")
            t = time.time()
            feats = model(rgb, another, return_features=True)
            out = feats.pop("out")
            dt = time.time() - t
            save(d, "rgb", rgb)
            save(d, "another", another)
            save(d, "logits", out)
            if args.features:
                for name, t_ in feats.items():
                    save(d, name, t_)
            open(os.path.join(d, "complete"), "w").close()
            print(f"{w}x{h}: forward {dt:.2f} s")
            describe(out, feats)


if __name__ == "__main__":
    main()
