"""Every registered enhancer against the stage contract, over dtypes and precisions, and in the chain."""

import pytest
import torch
from nighttrack.enhancers import ENHANCERS, build_enhancer, list_enhancers
from nighttrack.enhancers.dce import DCENet
from nighttrack.enhancers.losses import DCELoss

from nighttrack.chain import StageChain
from nighttrack.precision import autocast

#: The learned rows (a network with weights), read from the family table.
LEARNED = tuple(e.name for e in ENHANCERS.entries() if e.target.endswith(":build_learned"))


def _build(name):
    return build_enhancer(name, weights="random") if name in LEARNED else build_enhancer(name)


@pytest.mark.parametrize("name", list_enhancers())
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_contract_any_size_and_dtype(name, dtype):
    torch.manual_seed(0)
    stage = _build(name)
    x = (torch.rand(2, 3, 37, 29) * 0.3).to(dtype)
    with torch.inference_mode():
        y = stage(x)
    assert y.shape == x.shape and y.dtype == dtype
    assert torch.isfinite(y).all() and float(y.min()) >= 0 and float(y.max()) <= 1


@pytest.mark.parametrize("name", ["dce", "gamma"])
def test_bf16_autocast_close_to_fp32(name):
    torch.manual_seed(0)
    stage = _build(name)
    x = torch.rand(1, 3, 48, 48) * 0.3
    with torch.inference_mode():
        ref = stage(x)
        with autocast("cpu", "bf16"):
            low = stage(x).float()
    assert float((ref - low).abs().max()) < 0.05


def test_dce_in_the_tracker_chain():
    torch.manual_seed(0)
    stage = build_enhancer("dce", weights="random")
    crop = torch.rand(1, 3, 127, 127) * 60  # BGR, 0-255, as pysot crops it
    rgb = StageChain([stage])(crop, kind="template")
    bgr = StageChain([stage], channel_order="bgr")(crop, kind="search")
    assert rgb.shape == crop.shape and float(rgb.max()) <= 255 and float(rgb.min()) >= 0
    with torch.inference_mode():
        manual = stage((crop / 255).flip(1)).flip(1) * 255
    assert torch.allclose(rgb, manual, atol=1e-4)
    assert not torch.allclose(rgb, bgr)  # the official BGR feeding quirk changes the output


def test_dce_gradcheck_float64():
    torch.manual_seed(0)
    net = DCENet(1).double()
    x = (torch.rand(1, 3, 6, 6, dtype=torch.float64) * 0.3).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda t: net(t)[0], (x,), eps=1e-6, atol=1e-5)
    big = torch.rand(1, 3, 32, 32, dtype=torch.float64) * 0.3
    out, r = net(big)
    total, _ = DCELoss()(out, big, r)
    total.backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in net.parameters())
