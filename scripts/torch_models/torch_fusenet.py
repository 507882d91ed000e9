"""FuseNet-SF5 (fusenet-pytorch's FusenetGenerator) in plain PyTorch, written from
/work/shared/spec/fusenet.md.

The independent reference the C++/Vulkan engine is checked against (no torchvision: the VGG16-BN
encoders are built here). Module names and registration order are chosen so that state_dict()
matches the published checkpoint layout exactly (spec file state_dict_fusenet.txt).

    model = build_fusenet(2); randomize_fusenet_(model, seed=0)    # eval mode
    logits = model(rgb, depth)                      # 1 x L x H x W raw logits (no BN/ReLU at the end)
    feats = model(rgb, depth, return_features=True)  # d1..d5, f1..f5, p1..p5, id1..id5, dec5..dec2, out

    /usr/bin/python3 scripts/torch_models/torch_fusenet.py       # self-check: state_dict vs spec, tie rule
"""
import os
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bn_calibration import calibrate_batchnorms_, uniform as _uniform  # noqa: E402

NUM_LABELS = 2
PARAMS_2_LABELS = 44_166_146
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # scripts/torch_models/..
# The repo's copy of the spec's list (tests/fixtures/spec), so that the check never depends on a
# folder outside the repo and never skips.
SPEC_STATE_DICT = os.path.join(REPO, "tests", "fixtures", "spec", "state_dict_fusenet.txt")

# Channel chains per block (VGG16 layout); the decoder mirrors it, shrinking on its last conv.
ENC = ((64, 64), (128, 128), (256, 256, 256), (512, 512, 512), (512, 512, 512))
DEC = {5: (512, 512, 512, 512), 4: (512, 512, 512, 256), 3: (256, 256, 256, 128), 2: (128, 128, 64)}


def cbr(chain):
    """(conv 3x3 pad 1 with bias -> BN -> ReLU) per step: convs land at Sequential indices 0, 3, 6."""
    layers = []
    for cin, cout in zip(chain[:-1], chain[1:]):
        layers += [nn.Conv2d(cin, cout, 3, 1, 1, bias=True), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class FuseNet(nn.Module):
    def __init__(self, num_labels=NUM_LABELS):
        super().__init__()
        self.num_labels = num_labels
        # Registration order = published state_dict order: RGB encoder 1-5, depth encoder 1-5, decoder 5-1.
        for stream, in_ch in (("RGB", 3), ("DEPTH", 1)):
            ch = in_ch
            for k, outs in enumerate(ENC, 1):
                setattr(self, f"CBR{k}_{stream}_ENC", cbr((ch,) + outs))
                ch = outs[-1]
        for k in (5, 4, 3, 2):
            setattr(self, f"CBR{k}_RGB_DEC", cbr(DEC[k]))
        # Last block: conv + BN + ReLU, then the classifier conv with no BN/ReLU (index 3).
        self.CBR1_RGB_DEC = nn.Sequential(nn.Conv2d(64, 64, 3, 1, 1), nn.BatchNorm2d(64), nn.ReLU(),
                                          nn.Conv2d(64, num_labels, 3, 1, 1))
        # Stateless, so they do not appear in the state_dict. Dropouts are omitted: identity in eval.
        self.pool = nn.MaxPool2d(2, 2, return_indices=True)
        self.unpool = nn.MaxUnpool2d(2, 2)

    def forward(self, rgb, depth, return_features=False):
        f = {}
        # Depth encoder: its own weights, its pooling indices are unused, never fused back.
        x = depth
        for k in range(1, 6):
            x = f[f"d{k}"] = getattr(self, f"CBR{k}_DEPTH_ENC")(x)
            if k < 5:
                x = F.max_pool2d(x, 2, 2)
        # RGB encoder: after each block's ReLU, mean-fuse with the depth block, then pool the fused map.
        y = rgb
        for k in range(1, 6):
            y = getattr(self, f"CBR{k}_RGB_ENC")(y)
            y = f[f"f{k}"] = (y + f[f"d{k}"]) / 2
            y, f[f"id{k}"] = self.pool(y)
            f[f"p{k}"] = y
        # Decoder: unpool5 needs the pre-pool5 size (H/16 may be odd); the others are exact 2x.
        for k in range(5, 0, -1):
            y = self.unpool(y, f[f"id{k}"], output_size=f["f5"].shape[-2:] if k == 5 else None)
            y = getattr(self, f"CBR{k}_RGB_DEC")(y)
            if k > 1:
                f[f"dec{k}"] = y
        f["out"] = y
        return f if return_features else y


def count_parameters(model):
    return sum(p.numel() for p in model.parameters())


def build_fusenet(num_labels=NUM_LABELS):
    model = FuseNet(num_labels)
    n = count_parameters(model)
    # Labels only change the classifier: 64*9*L weights + L biases.
    expected = PARAMS_2_LABELS + (num_labels - 2) * (64 * 9 + 1)
    assert n == expected, f"{n} parameters, expected {expected}"
    return model.eval()


def check_state_dict_matches_spec(sd, path=SPEC_STATE_DICT):
    """Asserts names, shapes, dtypes and order equal the spec list (the classifier's shape follows
    the model's label count); raises FileNotFoundError when the spec file is absent."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"check_state_dict_matches_spec: {path}: the spec's state_dict list is missing")
    labels = sd["CBR1_RGB_DEC.3.bias"].shape[0]
    expected = []
    with open(path) as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            name, shape, dtype = line.rstrip("\n").split("\t")
            if name == "CBR1_RGB_DEC.3.weight":
                shape = f"{labels}x64x3x3"
            elif name == "CBR1_RGB_DEC.3.bias":
                shape = str(labels)
            expected.append((name, shape, dtype))
    got = [(k, "x".join(map(str, v.shape)) if v.dim() else "scalar", str(v.dtype).replace("torch.", ""))
           for k, v in sd.items()]
    assert len(got) == len(expected), f"{len(got)} entries, spec has {len(expected)}"
    for i, (g, e) in enumerate(zip(got, expected)):
        assert g == e, f"entry {i}: got {g}, spec {e}"
    return True


def make_inputs(gen, h, w, batch=1, density=0.1):
    """rgb in [0, 1); depth like a projected sparse LiDAR map: ~density of the pixels in (0, 0.4],
    the rest exactly 0 (so whole 2x2 windows of the fused map can be zero and tie)."""
    rgb = torch.rand((batch, 3, h, w), generator=gen)
    mask = torch.rand((batch, 1, h, w), generator=gen) < density
    values = 0.4 * (1.0 - torch.rand((batch, 1, h, w), generator=gen))  # (0, 0.4]
    return rgb, torch.where(mask, values, torch.zeros(()))


def window_offsets(idx, in_w):
    """Flat max-pool indices (h * W_in + w) -> float32 window offset dy * 2 + dx in 0..3, the
    2-bit form the engine stores. Asserts every index lies in its own 2x2 window."""
    hh, ww = idx // in_w, idx % in_w
    rows = torch.arange(idx.shape[-2]).view(-1, 1) * 2
    cols = torch.arange(idx.shape[-1]).view(1, -1) * 2
    dy, dx = hh - rows, ww - cols
    assert ((dy >= 0) & (dy <= 1) & (dx >= 0) & (dx <= 1)).all(), "pool index outside its window"
    return (dy * 2 + dx).float()


def pool_ties(fused):
    """Fraction of 2x2 pool windows that are all zero, and of windows whose max occurs twice or more."""
    h, w = fused.shape[-2] // 2 * 2, fused.shape[-1] // 2 * 2
    win = fused[..., :h, :w].unfold(-2, 2, 2).unfold(-2, 2, 2).flatten(-2)
    mx = win.max(-1, keepdim=True).values
    return (win == 0).all(-1).float().mean().item(), ((win == mx).sum(-1) > 1).float().mean().item()


def logit_stats(out):
    """Top-1 minus top-2 logit margin and per-class argmax fractions."""
    top = out.topk(2, dim=1).values
    margin = top[:, 0] - top[:, 1]
    cls = out.argmax(1)
    frac = [(cls == c).float().mean().item() for c in range(out.shape[1])]
    return margin, frac


@torch.no_grad()
def randomize_fusenet_(model, seed, calib_h=64, calib_w=96, calib_batch=4, verbose=False):
    """Seeded random weights with non-identity BN statistics that keep activations O(1).

    Conv weights ~ N(0, 2/fan_in) (He, ReLU gain), conv biases ~ U(-0.1, 0.1), BN gamma ~
    U(0.5, 1.5), beta ~ U(-0.2, 0.2). running_mean/var are calibrated on a seeded sparse-depth
    calib_h x calib_w batch: a forward pre-hook sets each BN's stats from its actual input (mean +
    0.1 std N(0,1) offset, var * U(0.7, 1.4)) just before it runs, so each BN sees calibrated
    predecessors. Without BN on the classifier its logits would carry a global offset from the
    post-ReLU mean of its input (one class everywhere), so its bias is centred on the calibration
    batch's mean logit and then gets the U(-0.1, 0.1) draw. Returns the model in eval mode."""
    g = torch.Generator().manual_seed(seed)

    def uniform(shape, lo, hi):
        return _uniform(g, shape, lo, hi)

    for mod in model.modules():
        if isinstance(mod, nn.Conv2d):
            w = mod.weight
            w.copy_(torch.randn(w.shape, generator=g) * (2.0 / w[0].numel()) ** 0.5)
            mod.bias.copy_(uniform(mod.bias.shape, -0.1, 0.1))
        elif isinstance(mod, nn.BatchNorm2d):
            mod.weight.copy_(uniform(mod.weight.shape, 0.5, 1.5))
            mod.bias.copy_(uniform(mod.bias.shape, -0.2, 0.2))
            mod.num_batches_tracked.fill_(int(torch.randint(1, 1000, (1,), generator=g)))

    feats = calibrate_batchnorms_(model, g, lambda: model(*make_inputs(g, calib_h, calib_w, calib_batch), return_features=True))
    # The calibration mean already contains the first bias draw, so this leaves -mean(W x) + U.
    last = model.CBR1_RGB_DEC[3]
    last.bias.sub_(feats["out"].mean(dim=(0, 2, 3))).add_(uniform(last.bias.shape, -0.1, 0.1))
    if verbose:
        out = feats["out"]
        stds = " ".join(f"{k}={feats[k].std():.3g}" for k in ("d1", "f1", "f3", "f5", "dec5", "dec2"))
        print(f"calibration {calib_w}x{calib_h}x{calib_batch}: {stds} out={out.std():.3g}")
    return model


if __name__ == "__main__":
    torch.set_num_threads(2)
    for labels in (2, 41):
        m = build_fusenet(labels)
        print(f"labels={labels}: {count_parameters(m)} parameters, {len(m.state_dict())} entries,",
              "spec check", check_state_dict_matches_spec(m.state_dict()) and "passed")
    # The tie rule the engine must follow: the first maximum in row-major window order wins, so an
    # all-zero window (common after ReLU + sparse depth) selects its top-left element.
    _, idx = F.max_pool2d(torch.zeros(1, 1, 2, 2), 2, 2, return_indices=True)
    _, idx2 = F.max_pool2d(torch.tensor([[[[0.0, 1.0], [1.0, 1.0]]]]), 2, 2, return_indices=True)
    print(f"tie rule: all-zero 2x2 window -> index {idx.item()} (top-left); [[0,1],[1,1]] -> index "
          f"{idx2.item()} (first max, top-right)")
    assert idx.item() == 0 and idx2.item() == 1
