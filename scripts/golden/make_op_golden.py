#!/usr/bin/env python3
"""Golden values for the CPU reference ops, computed by PyTorch (Debian's python3-torch).

Writes small .npy fixtures (inputs and PyTorch's outputs) into tests/fixtures/ops/. The C++
test tests/test_ref_vs_torch.cpp feeds the same inputs to reference/ops/* and compares.
Rerun:  /usr/bin/python3 scripts/golden/make_op_golden.py [--out tests/fixtures/ops]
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
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "..", "tests", "fixtures", "ops"))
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
    # SNE-RoadSeg's CNN ops (drawn after the others, so earlier fixtures keep their values).
    # eval BatchNorm2d, eps 1e-5, with non-identity running statistics
    x, gm, bt, mean, var = rnd(1, 5, 6, 7, scale=3), rnd(5), rnd(5), rnd(5), rnd(5) + 1.5
    for n, t in (("bn_x", x), ("bn_gamma", gm), ("bn_beta", bt), ("bn_mean", mean), ("bn_var", var),
                 ("bn_y", F.batch_norm(x, mean, var, gm, bt, training=False, eps=1e-5))):
        save(args.out, n, t)
    # max_pool2d 3x3/2 pad 1 (the stem's), and 2x2/2 on odd sizes
    x = rnd(1, 4, 9, 11)
    save(args.out, "maxpool_x", x)
    save(args.out, "maxpool_y_3_2_1", F.max_pool2d(x, 3, 2, 1))
    save(args.out, "maxpool_y_2_2_0", F.max_pool2d(x, 2, 2, 0))
    # bilinear x2 with align_corners=True, from sizes 1, odd and even (the decoder's upsampling)
    for h, wd in ((1, 1), (3, 5), (4, 6), (11, 20)):
        x = rnd(1, 2, h, wd)
        save(args.out, "upac_x_%dx%d" % (h, wd), x)
        save(args.out, "upac_y_%dx%d" % (h, wd),
             F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True))
    # dense conv2d through the im2col reference: the stem (7x7/2), a stride-2 1x1, a wide 3x3
    for name, cin, h, wd, cout, k, st, pd in (("im2col_stem", 3, 21, 18, 8, 7, 2, 3),
                                              ("im2col_ds", 16, 10, 8, 12, 1, 2, 0),
                                              ("im2col_wide", 96, 6, 9, 16, 3, 1, 1)):
        x, wt, bs = rnd(1, cin, h, wd), rnd(cout, cin, k, k), rnd(cout)
        for n, t in ((name + "_x", x), (name + "_w", wt), (name + "_b", bs),
                     (name + "_y", F.conv2d(x, wt, bs, stride=st, padding=pd))):
            save(args.out, n, t)
    print("wrote golden op fixtures to", os.path.abspath(args.out))


if __name__ == "__main__":
    main()
