#!/usr/bin/env python3
"""Golden values for the CPU reference ops, computed by PyTorch (Debian's python3-torch).

Writes small .npy fixtures (inputs and PyTorch's outputs) into tests/fixtures/ops/. The C++
test tests/test_ref_vs_torch.cpp feeds the same inputs to model/ref/* and compares.
Rerun:  /usr/bin/python3 scripts/make_op_golden.py [--out tests/fixtures/ops]
"""
import argparse
import os

import numpy as np
import torch
import torch.nn.functional as F


def save(out, name, t):
    np.save(os.path.join(out, name + ".npy"), np.ascontiguousarray(t.detach().numpy().astype(np.float32)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "ops"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    g = torch.Generator().manual_seed(1234)
    rnd = lambda *s, scale=1.0: (torch.rand(*s, generator=g) * 2 - 1) * scale

    # linear: x [13, 37] w [29, 37] b [29]
    x, w, b = rnd(13, 37), rnd(29, 37), rnd(29)
    for n, t in (("linear_x", x), ("linear_w", w), ("linear_b", b), ("linear_y", F.linear(x, w, b))):
        save(args.out, n, t)
    # layernorm: eps 1e-6 over 67 channels, rows offset so the mean matters
    x, gm, bt = rnd(11, 67, scale=3) + 2, rnd(67), rnd(67)
    for n, t in (("layernorm_x", x), ("layernorm_gamma", gm), ("layernorm_beta", bt),
                 ("layernorm_y", F.layer_norm(x, (67,), gm, bt, eps=1e-6))):
        save(args.out, n, t)
    # elementwise
    a, c = rnd(1001, scale=6), rnd(1001, scale=6)
    for n, t in (("ew_a", a), ("ew_b", c), ("ew_add", a + c), ("ew_mul", a * c), ("ew_sigmoid", torch.sigmoid(a)),
                 ("ew_gelu", F.gelu(a)), ("ew_relu", F.relu(a))):
        save(args.out, n, t)
    # softmax over the last dim
    x = rnd(9, 211, scale=8)
    save(args.out, "softmax_x", x)
    save(args.out, "softmax_y", torch.softmax(x, dim=-1))
    # conv2d cases: (name, cin, h, w, cout, k, stride, pad, groups)
    for name, cin, h, wd, cout, k, s, p, gr in (("conv_patch", 3, 19, 23, 8, 7, 4, 3, 1),
                                                ("conv_s2", 6, 11, 9, 10, 3, 2, 1, 1),
                                                ("conv_dw", 12, 10, 7, 12, 3, 1, 1, 12),
                                                ("conv_sr", 8, 16, 24, 8, 8, 8, 0, 1),
                                                ("conv_grp", 6, 8, 8, 9, 3, 1, 1, 3)):
        x, wt, bs = rnd(1, cin, h, wd), rnd(cout, cin // gr, k, k), rnd(cout)
        save(args.out, name + "_x", x)
        save(args.out, name + "_w", wt)
        save(args.out, name + "_b", bs)
        save(args.out, name + "_y", F.conv2d(x, wt, bs, stride=s, padding=p, groups=gr))
    # bilinear, align_corners=False: up x2, x4, x8, non-integer up and down
    x = rnd(1, 3, 5, 7)
    save(args.out, "resize_x", x)
    for oh, ow in ((10, 14), (20, 28), (40, 56), (13, 17), (3, 4)):
        save(args.out, "resize_y_%dx%d" % (oh, ow), F.interpolate(x, size=(oh, ow), mode="bilinear", align_corners=False))
    # attention: q [N, C], k, v [M, C], heads 2
    n, m, ch, heads = 37, 19, 16, 2
    q, k, v = rnd(n, ch), rnd(m, ch), rnd(m, ch)
    d = ch // heads
    qh = q.reshape(n, heads, d).transpose(0, 1)
    kh = k.reshape(m, heads, d).transpose(0, 1)
    vh = v.reshape(m, heads, d).transpose(0, 1)
    o = (torch.softmax(qh @ kh.transpose(1, 2) * d ** -0.5, dim=-1) @ vh).transpose(0, 1).reshape(n, ch)
    for nm, t in (("attn_q", q), ("attn_k", k), ("attn_v", v), ("attn_o", o)):
        save(args.out, nm, t)
    print("wrote golden op fixtures to", os.path.abspath(args.out))


if __name__ == "__main__":
    main()
