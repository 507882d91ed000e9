"""What the model golden scripts (make_sne_roadseg_golden.py, make_fusenet_golden.py) share: size
parsing, atomic writes, and the weights made once per seed and reused across sizes."""
import glob
import os
import re
import time

import numpy as np
import torch

from safetensors_writer import write_safetensors

EXTRAS = ("weights_legacy.pth", "weights.safetensors")


def parse_sizes(text, multiple, why):
    """'96x64,176x112' -> [(96, 64), (176, 112)]; each a multiple of `multiple` and >= 32."""
    sizes = []
    for item in text.split(","):
        try:
            w, h = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise SystemExit(f"--sizes: {item!r} is not WIDTHxHEIGHT")
        if w < 32 or h < 32 or w % multiple or h % multiple:
            raise SystemExit(f"--sizes: {item} must be multiples of {multiple} and >= 32 ({why})")
        sizes.append((w, h))
    return sizes


def atomic(path, write):
    """Write via a temporary name so an interrupted run never leaves a truncated file behind."""
    tmp = path + ".tmp"
    write(tmp)
    os.replace(tmp, path)


def get_weights(out, tag, model, randomize, check, legacy, safetensors):
    """Loads OUT/weights.pth into `model` when OUT/weights.seed holds `tag`; otherwise removes
    everything made from older weights, calls randomize(model) and saves. Then writes the legacy
    and safetensors copies asked for, and runs check(state_dict)."""
    pth, seed_file = os.path.join(out, "weights.pth"), os.path.join(out, "weights.seed")
    t = time.time()
    if os.path.exists(pth) and os.path.exists(seed_file) and open(seed_file).read().strip() == tag:
        model.load_state_dict(torch.load(pth), strict=True)
        model.eval()
        print(f"reused {pth} ({tag}) in {time.time() - t:.1f} s")
    else:
        # Anything made from older weights is stale now, per-size data included.
        sized = [d for d in glob.glob(os.path.join(out, "*x*")) if re.fullmatch(r"\d+x\d+", os.path.basename(d))]
        for stale in [seed_file] + [os.path.join(out, e) for e in EXTRAS] + \
                [f for d in sized for f in glob.glob(os.path.join(d, "*.npy")) + [os.path.join(d, "complete")]]:
            if os.path.exists(stale):
                os.remove(stale)
        randomize(model)
        print(f"randomized in {time.time() - t:.1f} s")
        atomic(pth, lambda p: torch.save(model.state_dict(), p))
        with open(seed_file, "w") as fh:
            fh.write(tag + "\n")
    sd = model.state_dict()
    check(sd)
    legacy_path, st_path = os.path.join(out, EXTRAS[0]), os.path.join(out, EXTRAS[1])
    if legacy and not os.path.exists(legacy_path):
        atomic(legacy_path, lambda p: torch.save(sd, p, _use_new_zipfile_serialization=False))
    if safetensors and not os.path.exists(st_path):
        atomic(st_path, lambda p: write_safetensors(p, sd))
    print(f"weights ready in {time.time() - t:.1f} s")
    return model


def size_dir(out, w, h):
    """OUT/WxH/, its 'complete' marker removed until the size is written again."""
    d = os.path.join(out, f"{w}x{h}")
    os.makedirs(d, exist_ok=True)
    if os.path.exists(os.path.join(d, "complete")):
        os.remove(os.path.join(d, "complete"))
    return d


def input_generator(seed, w, h):
    """Inputs seeded from (seed, W, H), so they differ per size."""
    return torch.Generator().manual_seed((seed * 100_003 + w) * 100_003 + h)


def save(d, name, t):
    np.save(os.path.join(d, name + ".npy"), t.detach().contiguous().numpy().astype(np.float32))
