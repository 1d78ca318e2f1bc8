"""The helpers of the stage module that the enhancers and the denoisers share."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from nighttrack.errors import InputContractError
from nighttrack.stage import NetStage, bgr_to_tensor, pad_to_multiple, tensor_to_bgr, upsample_bilinear


def test_frame_tensor_round_trip_is_exact():
    frame = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    x = bgr_to_tensor(frame)
    assert x.shape == (1, 3, 5, 7) and x.dtype == torch.float32
    assert float(x[0, 0, 1, 2]) == pytest.approx(frame[1, 2, 2] / 255.0)  # RGB: red is BGR's last
    assert np.array_equal(tensor_to_bgr(x), frame)
    with pytest.raises(InputContractError, match="H x W x 3"):
        bgr_to_tensor(frame[:, :, 0])


def test_pad_to_multiple_pads_bottom_right_only_where_needed():
    x = torch.rand(1, 3, 5, 8)
    y, h, w = pad_to_multiple(x, 4)
    assert y.shape == (1, 3, 8, 8) and (h, w) == (5, 8)
    assert torch.equal(y[..., :5, :], x) and torch.equal(y[..., 5, :], x[..., 3, :])  # reflected
    assert pad_to_multiple(x, 1)[0] is x


def test_net_stage_crops_back_and_clamps():
    class Shift(nn.Module):
        def forward(self, x):
            assert x.shape[-2] % 8 == 0 and x.shape[-1] % 8 == 0  # it sees the padded input
            return x + 0.5

    stage = NetStage(Shift(), "shift", multiple=8)
    x = torch.rand(2, 3, 13, 10, dtype=torch.float64)
    out = stage(x)
    assert out.shape == x.shape and out.dtype == torch.float64
    assert torch.allclose(out, (x + 0.5).clamp(0, 1))


@pytest.mark.parametrize("align_corners", [False, True])
@pytest.mark.parametrize(("h", "w", "factor"), [(9, 5, 2), (18, 18, 4), (36, 12, 8), (24, 24, 12), (7, 3, 1)])
def test_upsample_bilinear_is_torch_bilinear(h, w, factor, align_corners):
    x = torch.rand(2, 3, h, w)
    ref = torch.nn.functional.interpolate(
        x, scale_factor=factor, mode="bilinear", align_corners=align_corners
    )
    out = upsample_bilinear(x, factor, align_corners=align_corners)
    assert out.shape == ref.shape and torch.allclose(out, ref, atol=1e-6)
    base = torch.rand_like(ref)
    assert torch.allclose(upsample_bilinear(x, factor, align_corners, add_to=base), base + ref, atol=1e-6)


def test_upsample_bilinear_passes_gradients_and_keeps_dtype():
    x = torch.rand(1, 3, 6, 6, dtype=torch.float64, requires_grad=True)
    out = upsample_bilinear(x, 4)
    assert out.dtype == torch.float64
    out.sum().backward()
    # every input sample spreads a total weight of factor^2 over the output (interior and edges alike)
    assert torch.allclose(x.grad, torch.full_like(x, 16.0))


def test_upsample_bilinear_first_called_in_inference_mode_still_trains():
    # the interpolation matrices are cached per size: a stage run under inference_mode (a benchmark)
    # first must not leave an inference tensor that a later training step cannot save for backward
    with torch.inference_mode():
        upsample_bilinear(torch.rand(1, 1, 7, 5), 3)
    x = torch.rand(1, 1, 7, 5, requires_grad=True)
    upsample_bilinear(x, 3, add_to=torch.zeros(1, 1, 21, 15)).sum().backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()


def test_chain_runs_stages_without_a_second_range_check(monkeypatch):
    import nighttrack.stage as stage_mod
    from nighttrack.chain import build_chain

    calls = []
    real = stage_mod.check_image_tensor
    monkeypatch.setattr(
        stage_mod,
        "check_image_tensor",
        lambda x, name="input", check_range=True: calls.append(check_range) or real(x, name, check_range),
    )
    a = NetStage(nn.Identity(), "a")
    b = NetStage(nn.Identity(), "b")
    chain = build_chain(enhancer=a, denoiser=b)
    crop = torch.rand(1, 3, 16, 16) * 255
    out = chain(crop)
    assert calls == [False, False]  # shapes checked, range not
    assert torch.allclose(out, crop.clamp(0, 255), atol=1e-3)
    a(torch.rand(1, 3, 8, 8))
    assert calls[-1] is True  # called directly, a stage checks everything
    with pytest.raises(InputContractError, match="N x 3 x H x W"):
        a.forward_trusted(torch.rand(1, 1, 8, 8))
