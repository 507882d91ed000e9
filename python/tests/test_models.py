"""offnet.load / random_model: the ModelInfo of a checkpoint, and Model.forward against `offnet net`
bit for bit (CPU reference and the default device), with 1x3xHxW and 3xHxW inputs."""

import os

import numpy as np
import pytest

import offnet


@pytest.fixture(scope="module")
def b1(scratch):
    model = offnet.random_model("offnet-b1", seed=3)
    path = os.path.join(scratch, "forward-b1.safetensors")
    model.save(path)
    return model, path


def test_model_info(b1):
    model, path = b1
    info = offnet.load(path).info
    assert (info.kind, info.architecture, info.second_input, info.second_channels) == ("offnet", "offnet-b1",
                                                                                     "normals", 3)
    assert (info.size_multiple, info.output_divisor, info.num_classes) == (32, 4, 2)
    assert info.parameters == model.info.parameters > 1_000_000
    assert "OFF-Net" in info.name and "offnet-b1" in repr(info)
    b2 = offnet.random_model("offnet-b2").info
    assert b2.paper_row["iou"] == pytest.approx(82.3)
    assert offnet.random_model("fusenet").info.second_input == "depth"
    assert "sne-roadseg" in offnet.known_architectures()
    with pytest.raises(offnet.InvalidArgument, match="multiple of 32"):
        info.check_size(100, 64)


@pytest.mark.parametrize("device", ["cpu", None])
def test_forward_matches_net(cli, scratch, b1, device):
    model, path = b1
    rng = np.random.default_rng(1)
    rgb = rng.random((1, 3, 64, 96), dtype=np.float32)
    sn = rng.uniform(-1, 1, (1, 3, 64, 96)).astype(np.float32)
    rgb_path, sn_path, out = (os.path.join(scratch, f"{k}-{device}.npy") for k in ("rgb", "sn", "logits"))
    np.save(rgb_path, rgb)
    np.save(sn_path, sn)
    cli("net", "--weights", path, "--rgb", rgb_path, "--sn", sn_path, "--out", out,
        *(["--device", "cpu"] if device == "cpu" else []))
    logits = model.forward(rgb, sn, device=device)
    assert logits.shape == (1, 2, 16, 24) and logits.dtype == np.float32
    assert np.load(out).tobytes() == logits.tobytes()
    # 3 x H x W inputs, a second call (the cached device model): the same logits.
    assert np.array_equal(model.forward(rgb[0], sn[0], device=device), logits)
