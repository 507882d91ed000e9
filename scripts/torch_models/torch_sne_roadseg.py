"""SNE-RoadSeg (RoadSeg-152) in plain PyTorch, written from /work/shared/spec/sne-roadseg.md.

The independent reference the C++/Vulkan engine is checked against (no torchvision: the two
ResNet-152 encoders are built here). Attribute names and registration order are chosen so that
state_dict() matches the published checkpoint exactly (spec file state_dict_sne_roadseg.txt).

    model = build_roadseg(use_sne=True); randomize_roadseg_(model, seed=0)   # eval mode
    out = model(rgb, normals)                        # 1 x 2 x H x W, after final BN + ReLU
    feats = model(rgb, normals, return_features=True)  # named intermediate maps + 'out'

    /usr/bin/python3 scripts/torch_models/torch_sne_roadseg.py    # self-check: state_dict vs spec, counts
"""
import os
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bn_calibration import calibrate_batchnorms_, uniform as _uniform  # noqa: E402

NUM_LABELS = 2
PARAMS = {True: 201_324_806, False: 201_318_534}
# ResNet-152: (blocks, planes, stride of the first block) per stage; expansion 4.
STAGES = ((3, 64, 1), (8, 128, 2), (36, 256, 2), (3, 512, 2))
EXPANSION = 4
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # scripts/torch_models/..
# The repo's copy of the spec's list (tests/fixtures/spec), so that the check never depends on a
# folder outside the repo and never skips.
SPEC_STATE_DICT = os.path.join(REPO, "tests", "fixtures", "spec", "state_dict_sne_roadseg.txt")


class Bottleneck(nn.Module):
    """ResNet v1.5 bottleneck: the stride sits on the 3x3 conv (and on the 1x1 downsample)."""

    def __init__(self, in_ch, planes, stride):
        super().__init__()
        out_ch = planes * EXPANSION
        self.conv1 = nn.Conv2d(in_ch, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.conv3 = nn.Conv2d(planes, out_ch, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(out_ch)
        self.downsample = None
        if stride != 1 or in_ch != out_ch:
            self.downsample = nn.Sequential(nn.Conv2d(in_ch, out_ch, 1, stride, bias=False),
                                            nn.BatchNorm2d(out_ch))

    def forward(self, x):
        out = F.relu(self.bn1(self.conv1(x)))
        out = F.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        shortcut = x if self.downsample is None else self.downsample(x)
        return F.relu(out + shortcut)


def make_stage(in_ch, blocks, planes, stride):
    layers = [Bottleneck(in_ch, planes, stride)]
    layers += [Bottleneck(planes * EXPANSION, planes, 1) for _ in range(blocks - 1)]
    return nn.Sequential(*layers)


class ConvBlockNested(nn.Module):
    """conv_block_nested(in, mid=out, out): two (3x3 conv with bias -> BN -> ReLU)."""

    def __init__(self, in_ch, out_ch):
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, out_ch, 3, 1, 1, bias=True)
        self.bn1 = nn.BatchNorm2d(out_ch)
        self.conv2 = nn.Conv2d(out_ch, out_ch, 3, 1, 1, bias=True)
        self.bn2 = nn.BatchNorm2d(out_ch)

    def forward(self, x):
        return F.relu(self.bn2(self.conv2(F.relu(self.bn1(self.conv1(x))))))


class UpsampleLayer(nn.Module):
    """Bilinear x2 with align_corners=True (not half-pixel!) -> 3x3 conv (bias) -> BN -> ReLU."""

    def __init__(self, in_ch, out_ch):
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, out_ch, 3, 1, 1, bias=True)
        self.bn1 = nn.BatchNorm2d(out_ch)

    def forward(self, x):
        x = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True)
        return F.relu(self.bn1(self.conv1(x)))


# Decoder nodes in state_dict order: name -> (in channels, out channels).
CONV_BLOCKS = (("conv1_1", 128, 64), ("conv2_1", 512, 256), ("conv3_1", 1024, 512),
               ("conv4_1", 2048, 1024), ("conv1_2", 192, 64), ("conv2_2", 768, 256),
               ("conv3_2", 1536, 512), ("conv1_3", 256, 64), ("conv2_3", 1024, 256),
               ("conv1_4", 320, 64))
UP_LAYERS = (("up2_0", 256, 64), ("up2_1", 256, 64), ("up2_2", 256, 64), ("up2_3", 256, 64),
             ("up3_0", 512, 256), ("up3_1", 512, 256), ("up3_2", 512, 256),
             ("up4_0", 1024, 512), ("up4_1", 1024, 512), ("up5_0", 2048, 1024))


class RoadSeg(nn.Module):
    def __init__(self, use_sne=True, num_labels=NUM_LABELS):
        super().__init__()
        self.use_sne = use_sne
        # Registration order = published state_dict order: another-encoder, rgb-encoder, decoder.
        for stream, in_ch in (("another", 3 if use_sne else 1), ("rgb", 3)):
            setattr(self, f"encoder_{stream}_conv1", nn.Conv2d(in_ch, 64, 7, 2, 3, bias=False))
            setattr(self, f"encoder_{stream}_bn1", nn.BatchNorm2d(64))
            ch = 64
            for i, (blocks, planes, stride) in enumerate(STAGES):
                setattr(self, f"encoder_{stream}_layer{i + 1}", make_stage(ch, blocks, planes, stride))
                ch = planes * EXPANSION
        for name, cin, cout in CONV_BLOCKS:
            setattr(self, name, ConvBlockNested(cin, cout))
        for name, cin, cout in UP_LAYERS:
            setattr(self, name, UpsampleLayer(cin, cout))
        self.final = UpsampleLayer(64, num_labels)

    def stem(self, stream, x):
        return F.relu(getattr(self, f"encoder_{stream}_bn1")(getattr(self, f"encoder_{stream}_conv1")(x)))

    def forward(self, rgb, another, return_features=False):
        f = {}
        # Encoder: fusion is a plain sum; only the RGB stream continues from the fused tensor.
        r, a = self.stem("rgb", rgb), self.stem("another", another)
        f["rgb_stem"], f["another_stem"] = r, a
        fused = f["x1_0"] = r + a
        r, a = F.max_pool2d(fused, 3, 2, 1), F.max_pool2d(a, 3, 2, 1)
        for k in range(1, 5):
            r = getattr(self, f"encoder_rgb_layer{k}")(r)
            a = getattr(self, f"encoder_another_layer{k}")(a)
            f[f"rgb_layer{k}"], f[f"another_layer{k}"] = r, a
            r = f[f"x{k + 1}_0"] = r + a
        # UNet++ decoder: x{L}_{j} = conv{L}_{j}([x{L}_0 | ... | x{L}_{j-1} | up{L+1}_{j-1}(x{L+1}_{j-1})]).
        for j in range(1, 5):
            for level in range(1, 6 - j):
                skips = [f[f"x{level}_{i}"] for i in range(j)]
                up = getattr(self, f"up{level + 1}_{j - 1}")(f[f"x{level + 1}_{j - 1}"])
                f[f"x{level}_{j}"] = getattr(self, f"conv{level}_{j}")(torch.cat(skips + [up], dim=1))
        f["out"] = self.final(f["x1_4"])
        return f if return_features else f["out"]


def build_roadseg(use_sne=True):
    model = RoadSeg(use_sne=use_sne)
    n = count_parameters(model)
    assert n == PARAMS[use_sne], f"{n} parameters, expected {PARAMS[use_sne]}"
    return model


def count_parameters(model):
    return sum(p.numel() for p in model.parameters())


def check_state_dict_matches_spec(sd, path=SPEC_STATE_DICT, use_sne=True):
    """Asserts names, shapes, dtypes and order equal the spec list; raises
    FileNotFoundError when the spec file is absent. The depth variant differs only in encoder_another_conv1.weight."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"check_state_dict_matches_spec: {path}: the spec's state_dict list is missing")
    expected = []
    with open(path) as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            name, shape, dtype = line.rstrip("\n").split("\t")
            if not use_sne and name == "encoder_another_conv1.weight":
                shape = "64x1x7x7"
            expected.append((name, shape, dtype))
    got = [(k, "x".join(map(str, v.shape)) if v.dim() else "scalar", str(v.dtype).replace("torch.", ""))
           for k, v in sd.items()]
    assert len(got) == len(expected), f"{len(got)} entries, spec has {len(expected)}"
    for i, (g, e) in enumerate(zip(got, expected)):
        assert g == e, f"entry {i}: got {g}, spec {e}"
    return True


def make_inputs(gen, h, w, use_sne=True, batch=1):
    """rgb in [0, 1]; sne: unit normals with ny <= 0 (loader convention), depth: [0, 0.3]."""
    rgb = torch.rand((batch, 3, h, w), generator=gen)
    if use_sne:
        n = torch.randn((batch, 3, h, w), generator=gen)
        n = n / n.norm(dim=1, keepdim=True).clamp_min(1e-6)
        n[:, 1] = -n[:, 1].abs()
        return rgb, n
    return rgb, 0.3 * torch.rand((batch, 1, h, w), generator=gen)


@torch.no_grad()
def randomize_roadseg_(model, seed, calib_h=64, calib_w=96, calib_batch=4, verbose=False):
    """Seeded random weights with non-identity BN statistics that keep activations O(1).

    Conv weights ~ N(0, 1/fan_in), decoder conv biases ~ U(-0.1, 0.1), BN gamma ~ U(0.5, 1.5) but
    U(0.1, 0.4) for each bottleneck's bn3 (so the 50 residual sums per stream do not blow up),
    beta ~ U(-0.2, 0.2). running_mean/var are calibrated on a seeded calib_h x calib_w input: a
    forward pre-hook sets each BN's stats from its actual input (mean + 0.1 std N(0,1) offset,
    var * U(0.7, 1.4)) just before it runs, so every BN sees already-calibrated predecessors.
    Returns the model in eval mode."""
    g = torch.Generator().manual_seed(seed)

    def uniform(shape, lo, hi):
        return _uniform(g, shape, lo, hi)

    for name, mod in model.named_modules():
        if isinstance(mod, nn.Conv2d):
            w = mod.weight
            w.copy_(torch.randn(w.shape, generator=g) * (w[0].numel() ** -0.5))
            if mod.bias is not None:
                mod.bias.copy_(uniform(mod.bias.shape, -0.1, 0.1))
        elif isinstance(mod, nn.BatchNorm2d):
            lo, hi = (0.1, 0.4) if name.endswith(".bn3") else (0.5, 1.5)
            mod.weight.copy_(uniform(mod.weight.shape, lo, hi))
            mod.bias.copy_(uniform(mod.bias.shape, -0.2, 0.2))
            mod.num_batches_tracked.fill_(int(torch.randint(1, 1000, (1,), generator=g)))

    feats = calibrate_batchnorms_(model, g, lambda: model(*make_inputs(g, calib_h, calib_w, model.use_sne, calib_batch), return_features=True))
    if verbose:
        out = feats["out"]
        stds = " ".join(f"{k}={feats[k].std():.3g}" for k in ("x1_0", "x2_0", "x3_0", "x4_0", "x5_0", "x1_4"))
        print(f"calibration {calib_w}x{calib_h}: {stds} out={out.std():.3g}")
    return model


if __name__ == "__main__":
    torch.set_num_threads(2)
    for use_sne in (True, False):
        m = build_roadseg(use_sne)
        print(f"use_sne={use_sne}: {count_parameters(m)} parameters, {len(m.state_dict())} entries,",
              "spec check", check_state_dict_matches_spec(m.state_dict(), use_sne=use_sne) and "passed")
