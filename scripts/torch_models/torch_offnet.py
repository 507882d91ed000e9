"""OFF-Net (ORFD, Min et al. 2022) in PyTorch, written from /work/shared/spec/offnet.md section 2.

This is the reference the C++/Vulkan engine is checked against. Module names are chosen so that
state_dict() gives exactly the published checkpoint's entry names and shapes (see the spec's
state_dict_mit_b*.txt), including the modules the forward pass never uses (pam_1..4,
head.conv_seg) and the BatchNorm running statistics. Clarity over speed: attention materializes
the full score matrix.

The paper's ablation variants (spec section 7; the published code has none) are this model
changed as little as each needs, named "<encoder>-s<N>" for N < 4 encoder stages and
"<encoder>-sum" for 4 stages without the cross-attention fusion:
- N stages: stages N+1..4 (patch_embed, block, norm) and head.linear_c(N+1).. are not built;
  the head concatenates [cN, .., c1] (N x 256 channels into linear_fuse). pam_1..4 and cam stay.
- sum: no cam module; x1, y1 = x, y, so c1 = x and stage 2 reads x + y (the streams summed).
- depth (the input table's "RGB + depth"): the second stream is a 1-channel depth map. Its patch
  embedding is a module of its own, patch_embed1_depth (a 7x7 stride-4 conv from 1 channel, and
  its LayerNorm), registered after patch_embed1..4; block1 and norm1 stay shared by the streams.

    model = build_offnet("b1"); randomize_(model, seed=0); model.eval()
    logits = model(rgb, sn)                       # 1 x 2 x H/4 x W/4
    logits, feats = model(rgb, sn, return_features=True)
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

DEPTHS = {
    "b1": (2, 2, 2, 2),
    "b2": (3, 4, 6, 3),
    "b3": (3, 4, 18, 3),
    "b4": (3, 8, 27, 3),
    "b5": (3, 6, 40, 3),
}
DIMS = (64, 128, 320, 512)
HEADS = (1, 2, 5, 8)
SR_RATIOS = (8, 4, 2, 1)
MLP_RATIO = 4
DECODER_DIM = 256
NUM_CLASSES = 2

# Two LayerNorm flavours of the published code: nn.LayerNorm's default, and partial(eps=1e-6).
EPS_PATCH_AND_SR = 1e-5   # patch_embedI.norm, attn.norm
EPS_BLOCK_AND_STAGE = 1e-6  # blockI.J.norm1/norm2, normI
EPS_BN = 1e-5


def tokens_to_map(x, h, w):
    """B x N x C tokens (row-major y, x) -> B x C x h x w."""
    return x.transpose(1, 2).reshape(x.shape[0], x.shape[2], h, w)


def map_to_tokens(x):
    """B x C x h x w -> B x N x C."""
    return x.flatten(2).transpose(1, 2)


class OverlapPatchEmbed(nn.Module):
    def __init__(self, in_ch, dim, kernel, stride):
        super().__init__()
        self.proj = nn.Conv2d(in_ch, dim, kernel, stride, kernel // 2, bias=True)
        self.norm = nn.LayerNorm(dim, eps=EPS_PATCH_AND_SR)

    def forward(self, x):
        x = self.proj(x)
        h, w = x.shape[2:]
        return self.norm(map_to_tokens(x)), h, w


class Attention(nn.Module):
    """Efficient self-attention: keys/values from a spatially reduced (sr x sr conv) token map."""

    def __init__(self, dim, heads, sr):
        super().__init__()
        self.heads = heads
        self.head_dim = dim // heads
        self.sr_ratio = sr
        self.q = nn.Linear(dim, dim, bias=True)
        self.kv = nn.Linear(dim, 2 * dim, bias=True)
        self.proj = nn.Linear(dim, dim)
        if sr > 1:
            self.sr = nn.Conv2d(dim, dim, sr, sr, bias=True)
            self.norm = nn.LayerNorm(dim, eps=EPS_PATCH_AND_SR)

    def forward(self, x, h, w):
        b, n, c = x.shape
        q = self.q(x).reshape(b, n, self.heads, self.head_dim).permute(0, 2, 1, 3)
        src = x
        if self.sr_ratio > 1:
            src = self.norm(map_to_tokens(self.sr(tokens_to_map(x, h, w))))
        # kv channels [0, C) are k, [C, 2C) are v; head i takes [i*d, (i+1)*d) of each.
        kv = self.kv(src).reshape(b, -1, 2, self.heads, self.head_dim).permute(2, 0, 3, 1, 4)
        k, v = kv[0], kv[1]
        scores = (q @ k.transpose(-2, -1)) * self.head_dim ** -0.5
        out = scores.softmax(dim=-1) @ v
        return self.proj(out.transpose(1, 2).reshape(b, n, c))


class DWConv(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.dwconv = nn.Conv2d(dim, dim, 3, 1, 1, bias=True, groups=dim)

    def forward(self, x, h, w):
        return map_to_tokens(self.dwconv(tokens_to_map(x, h, w)))


class MixFFN(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.dwconv = DWConv(hidden)
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x, h, w):
        return self.fc2(F.gelu(self.dwconv(self.fc1(x), h, w)))  # exact (erf) GELU


class Block(nn.Module):
    def __init__(self, dim, heads, sr):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=EPS_BLOCK_AND_STAGE)
        self.attn = Attention(dim, heads, sr)
        self.norm2 = nn.LayerNorm(dim, eps=EPS_BLOCK_AND_STAGE)
        self.mlp = MixFFN(dim, dim * MLP_RATIO)

    def forward(self, x, h, w):
        x = x + self.attn(self.norm1(x), h, w)
        return x + self.mlp(self.norm2(x), h, w)


class PAM(nn.Module):
    """Position attention module of the published code: built (so it is in the checkpoint), never run."""

    def __init__(self, dim):
        super().__init__()
        self.alpha = nn.Parameter(torch.zeros(1))
        self.conv_b = nn.Conv2d(dim, dim // 8, 1)
        self.conv_c = nn.Conv2d(dim, dim // 8, 1)
        self.conv_d = nn.Conv2d(dim, dim, 1)


class CrossAttentionFusion(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.fc = nn.Linear(dim, dim)

    def forward(self, x, y):
        a = torch.sigmoid(self.fc(x + y))
        return a * x + x, (1 - a) * y + y


class TokenProjection(nn.Module):
    """head.linear_ci: per-pixel Linear(E_i, 256)."""

    def __init__(self, in_dim, out_dim):
        super().__init__()
        self.proj = nn.Linear(in_dim, out_dim)

    def forward(self, x):  # B x C x h x w -> B x 256 x h x w
        h, w = x.shape[2:]
        return tokens_to_map(self.proj(map_to_tokens(x)), h, w)


class ConvBNReLU(nn.Module):
    def __init__(self, in_ch, out_ch):
        super().__init__()
        self.conv = nn.Conv2d(in_ch, out_ch, 1, bias=False)
        self.bn = nn.BatchNorm2d(out_ch, eps=EPS_BN)

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class SegFormerHead(nn.Module):
    def __init__(self, stages=4):
        super().__init__()
        self.stages = stages
        self.conv_seg = nn.Conv2d(128, NUM_CLASSES, 1)  # mmseg base-head classifier; unused
        for i in reversed(range(stages)):  # linear_c4 first, as the published head registers them
            setattr(self, f"linear_c{i + 1}", TokenProjection(DIMS[i], DECODER_DIM))
        self.linear_fuse = ConvBNReLU(stages * DECODER_DIM, DECODER_DIM)
        self.linear_pred = nn.Conv2d(DECODER_DIM, NUM_CLASSES, 1)

    def forward(self, cs, feats=None):
        """cs: [c1, .., cN], one map per encoder stage."""
        size = cs[0].shape[2:]

        def up(x):
            return F.interpolate(x, size=size, mode="bilinear", align_corners=False)

        maps = [getattr(self, f"linear_c{i + 1}")(cs[i]) for i in range(self.stages)]
        fused = self.linear_fuse(torch.cat([up(m) for m in reversed(maps[1:])] + [maps[0]], dim=1))
        if feats is not None:
            feats["head_fused"] = fused
        return self.linear_pred(fused)


def parse_variant(name):
    """'b2' -> ('b2', 4, True, False); 'b2-s2' -> ('b2', 2, True, False); 'b2-sum' -> ('b2', 4, False,
    False); 'b2-depth' -> ('b2', 4, True, True): encoder, stages, cross-attention, depth stream."""
    encoder, _, ablation = name.partition("-")
    if encoder not in DEPTHS or ablation not in ("", "sum", "s1", "s2", "s3", "depth"):
        raise ValueError(f"unknown variant {name!r}; expected one of {sorted(DEPTHS)}, "
                         "optionally with -s1, -s2, -s3, -sum or -depth")
    stages = int(ablation[1]) if ablation in ("s1", "s2", "s3") else 4
    return encoder, stages, ablation != "sum", ablation == "depth"


class OFFNet(nn.Module):
    def __init__(self, variant="b2"):
        super().__init__()
        encoder, self.stages, self.cross_attention, self.depth_stream = parse_variant(variant)
        self.variant = variant
        depths = DEPTHS[encoder]
        # Registration order fixes the state_dict order of the published checkpoint.
        for i in range(4):
            setattr(self, f"pam_{i + 1}", PAM(DIMS[i]))
        if self.cross_attention:
            self.cam = CrossAttentionFusion(DIMS[0])
        for i in range(self.stages):
            in_ch = 3 if i == 0 else DIMS[i - 1]
            k, s = (7, 4) if i == 0 else (3, 2)
            setattr(self, f"patch_embed{i + 1}", OverlapPatchEmbed(in_ch, DIMS[i], k, s))
        if self.depth_stream:
            self.patch_embed1_depth = OverlapPatchEmbed(1, DIMS[0], 7, 4)
        for i in range(self.stages):
            setattr(self, f"block{i + 1}",
                    nn.ModuleList([Block(DIMS[i], HEADS[i], SR_RATIOS[i]) for _ in range(depths[i])]))
            setattr(self, f"norm{i + 1}", nn.LayerNorm(DIMS[i], eps=EPS_BLOCK_AND_STAGE))
        self.head = SegFormerHead(self.stages)

    def stage(self, i, x, embed=None):
        """Encoder stage i (1..4) on a B x C x H x W map; returns the output map. `embed`: another
        patch embedding than the stage's own (the depth stream's)."""
        tokens, h, w = (embed or getattr(self, f"patch_embed{i}"))(x)
        for blk in getattr(self, f"block{i}"):
            tokens = blk(tokens, h, w)
        return tokens_to_map(getattr(self, f"norm{i}")(tokens), h, w)

    def forward(self, rgb, sn, return_features=False):
        feats = {} if return_features else None
        x = self.stage(1, rgb)  # stage 1 runs twice, same weights
        y = self.stage(1, sn, self.patch_embed1_depth if self.depth_stream else None)  # sn: 1 x 1 x H x W depth
        h, w = x.shape[2:]
        if self.cross_attention:
            x1, y1 = self.cam(map_to_tokens(x), map_to_tokens(y))
        else:
            x1, y1 = map_to_tokens(x), map_to_tokens(y)
        cs = [tokens_to_map(x1, h, w)]
        fused = tokens_to_map(x1 + y1, h, w)
        for i in range(2, self.stages + 1):
            cs.append(self.stage(i, fused if i == 2 else cs[-1]))
        logits = self.head(cs, feats)
        if not return_features:
            return logits
        feats.update(stage1_rgb=x, stage1_sn=y, stage2_input=fused, logits=logits)
        feats.update({f"c{i + 1}": c for i, c in enumerate(cs)})
        return logits, feats


def build_offnet(variant="b2"):
    return OFFNet(variant)


@torch.no_grad()
def randomize_(model, seed=0):
    """Fills every parameter and buffer with seeded values that keep activations O(1):
    weights ~ U(-sqrt(3/fan_in), sqrt(3/fan_in)) (variance preserving), biases ~ U(-0.1, 0.1),
    norm weights ~ 1 + U(-0.2, 0.2), BN running_var ~ U(0.5, 1.5), running_mean ~ U(-0.2, 0.2)."""
    g = torch.Generator().manual_seed(seed)

    def uniform_(t, lo, hi):
        t.copy_(torch.rand(t.shape, generator=g, dtype=t.dtype) * (hi - lo) + lo)

    for name, mod in model.named_modules():
        if isinstance(mod, (nn.LayerNorm, nn.BatchNorm2d)):
            uniform_(mod.weight, 0.8, 1.2)
            uniform_(mod.bias, -0.1, 0.1)
            if isinstance(mod, nn.BatchNorm2d):
                uniform_(mod.running_mean, -0.2, 0.2)
                uniform_(mod.running_var, 0.5, 1.5)
                mod.num_batches_tracked.fill_(1000 + seed)
        elif isinstance(mod, (nn.Linear, nn.Conv2d)):
            w = mod.weight
            fan_in = w.shape[1] * (w[0, 0].numel() if w.dim() > 2 else 1)
            bound = math.sqrt(3.0 / fan_in)
            uniform_(w, -bound, bound)
            if mod.bias is not None:
                uniform_(mod.bias, -0.1, 0.1)
        elif isinstance(mod, PAM):
            uniform_(mod.alpha, -1.0, 1.0)
    return model


def count_parameters(model):
    return sum(p.numel() for p in model.parameters())
