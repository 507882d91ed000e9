"""Calibrated BatchNorm statistics for the seeded random reference networks
(torch_sne_roadseg.py, torch_fusenet.py): not identity, yet activations stay O(1) however deep."""
import torch
import torch.nn as nn


def uniform(g, shape, lo, hi):
    return torch.rand(shape, generator=g) * (hi - lo) + lo


def calibrate_batchnorms_(model, g, run):
    """In eval mode, a forward pre-hook sets each BatchNorm's running statistics from its actual
    input during run() (mean + 0.1 std N(0,1) offset, var * U(0.7, 1.4)) just before it runs, so
    every BN sees already-calibrated predecessors. Returns what run() returns."""
    def calibrate(mod, inputs):
        x = inputs[0]
        mean = x.mean(dim=(0, 2, 3))
        var = x.var(dim=(0, 2, 3), unbiased=False).clamp_min(1e-6)
        mod.running_mean.copy_(mean + 0.1 * var.sqrt() * torch.randn(mean.shape, generator=g))
        mod.running_var.copy_(var * uniform(g, var.shape, 0.7, 1.4))

    model.eval()
    hooks = [m.register_forward_pre_hook(calibrate) for m in model.modules() if isinstance(m, nn.BatchNorm2d)]
    try:
        return run()
    finally:
        for h in hooks:
            h.remove()
