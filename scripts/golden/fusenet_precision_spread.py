#!/usr/bin/env python3
"""How far PyTorch's own float32 FuseNet is from the same network in float64, on a golden folder
of make_fusenet_golden.py: the floor any float32 implementation's parity sits on. FuseNet's
max-unpooling places each value where its window's maximum was; two values of a window closer than
the float32 rounding swap places between implementations, and the decoder spreads that. At
1280x704 with the seeded random weights this floor is far above 1e-3 (see
tests/full/test_fusenet_full.cpp), while at the small sizes it is not reached.

    /usr/bin/python3 scripts/golden/fusenet_precision_spread.py GOLDEN_DIR WxH
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(1, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "torch_models"))  # the models
from torch_fusenet import build_fusenet  # noqa: E402


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    root, size = sys.argv[1], sys.argv[2]
    torch.set_num_threads(2)
    sd = torch.load(os.path.join(root, "weights.pth"))
    model = build_fusenet(sd["CBR1_RGB_DEC.3.weight"].shape[0])
    model.load_state_dict(sd)
    model.eval().double()
    d = os.path.join(root, size)
    rgb, depth = (torch.from_numpy(np.load(os.path.join(d, n + ".npy"))).double() for n in ("rgb", "another"))
    want = np.load(os.path.join(d, "logits.npy"))
    with torch.no_grad():
        out = model(rgb, depth).numpy()
    diff = np.abs(out - want)
    decided = np.abs(want[0, 1] - want[0, 0]) > 2e-3
    same = (out[0, 1] > out[0, 0]) == (want[0, 1] > want[0, 0])
    print(f"float64 vs float32 PyTorch at {size}: max abs {diff.max():.3g}, logits within 1e-3 "
          f"{(diff <= 1e-3).mean():.4f}, NMSE {(diff ** 2).sum() / (want ** 2).sum():.3g}, class agreement "
          f"where the margin > 2e-3 {same[decided].mean():.6f}")


if __name__ == "__main__":
    main()
