"""offnet random-weights and Model.save: checkpoints the published code loads. Each .pth goes
through torch.load and into the PyTorch definition of its network (scripts/torch_models/torch_*.py, written from
the published code) with load_state_dict(strict=True), so every name, shape and dtype matches; its
values equal those of the .safetensors the same command writes, read here with numpy alone (for
b1 and FuseNet: the writer's code is the same for every network, and SNE-RoadSeg's 800 MB twice
would cost CI half a minute). RoadSeg with depth differs from SNE-RoadSeg in one conv's input
channels, which identify_model checks against the spec's state dict."""

import json
import os
import struct
import sys

import numpy as np
import pytest
import torch

import offnet

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "torch_models"))
import torch_fusenet  # noqa: E402
import torch_offnet  # noqa: E402
import torch_sne_roadseg  # noqa: E402


def read_safetensors(path):
    """name -> numpy array, from the format's definition (u64 header length, JSON, raw data)."""
    with open(path, "rb") as f:
        blob = f.read()
    (n,) = struct.unpack("<Q", blob[:8])
    header = json.loads(blob[8:8 + n])
    out = {}
    for name, e in header.items():
        if name == "__metadata__":
            continue
        begin, end = e["data_offsets"]
        dtype = {"F32": "<f4", "I64": "<i8"}[e["dtype"]]
        out[name] = np.frombuffer(blob[8 + n + begin:8 + n + end], dtype=dtype).reshape(e["shape"])
    return out


COMPARED_WITH_SAFETENSORS = {"b1", "fusenet"}
PUBLISHED = {
    "b1": lambda: torch_offnet.build_offnet("b1"),
    "fusenet": torch_fusenet.build_fusenet,
    "sne-roadseg": lambda: torch_sne_roadseg.build_roadseg(use_sne=True),
}


@pytest.mark.parametrize("arch", sorted(PUBLISHED))
def test_random_weights_load_into_the_published_network(arch, cli, scratch):
    pth = os.path.join(scratch, f"random-{arch}.pth")
    st = os.path.join(scratch, f"random-{arch}.safetensors")
    try:
        for path in (pth, st) if arch in COMPARED_WITH_SAFETENSORS else (pth,):
            out = cli("random-weights", "--model", arch, "--seed", "7", "--out", path)
            assert out.startswith("wrote " + path)
        state = torch.load(pth)
        PUBLISHED[arch]().load_state_dict(state, strict=True)  # raises on any missing or extra entry
        if arch not in COMPARED_WITH_SAFETENSORS:
            return
        reference = read_safetensors(st)
        assert sorted(state) == sorted(reference)
        for name, tensor in state.items():
            assert tensor.is_contiguous() and not tensor.requires_grad, name
            assert tensor.dtype == (torch.int64 if reference[name].dtype.kind == "i" else torch.float32), name
            np.testing.assert_array_equal(tensor.numpy(), reference[name], err_msg=name)
    finally:
        for path in (pth, st):
            if os.path.exists(path):
                os.remove(path)


def test_model_save_writes_the_format_its_name_asks_for(scratch):
    model = offnet.random_model("offnet-b1", seed=2)
    pth, st = os.path.join(scratch, "saved-b1.pth"), os.path.join(scratch, "saved-b1.safetensors")
    model.save(pth)
    model.save(st)
    with open(pth, "rb") as f:
        assert f.read(4) == b"PK\x03\x04"  # torch.save's zip
    state = torch.load(pth)
    reference = read_safetensors(st)
    assert sorted(state) == sorted(reference)
    for name, tensor in state.items():
        np.testing.assert_array_equal(tensor.numpy(), reference[name], err_msg=name)
    assert offnet.load(pth).info.parameters == model.info.parameters
    with pytest.raises(offnet.InvalidArgument, match=r"\.safetensors, or as \.pth"):
        model.save(os.path.join(scratch, "saved-b1.bin"))
