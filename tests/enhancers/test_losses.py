import math

import pytest
import torch
from nighttrack.enhancers.losses import (
    DarkLighterLoss,
    DCELoss,
    DCELossWeights,
    centre_weight_map,
    color_constancy_loss,
    exposure_loss,
    illumination_smoothness_loss,
    spatial_consistency_loss,
)

from tests.enhancers.helpers import synthetic_dark


def test_exposure_loss_level_and_patches():
    assert float(exposure_loss(torch.full((2, 3, 32, 32), 0.6))) == pytest.approx(0.0, abs=1e-12)
    assert float(exposure_loss(torch.full((1, 3, 32, 32), 0.2))) == pytest.approx(0.16, abs=1e-6)
    x = torch.zeros(1, 3, 32, 32)
    x[..., :16, :16] = 0.6  # one of four 16 x 16 patches at the level
    assert float(exposure_loss(x)) == pytest.approx(3 * 0.36 / 4, abs=1e-6)


def test_color_constancy_value_and_grey_gradient_quirk():
    x = torch.zeros(1, 3, 4, 4)
    x[:, 0] = 0.5  # mr = 0.5, mg = mb = 0: D_rg = D_rb = 0.25, D_gb = 0
    assert float(color_constancy_loss(x)) == pytest.approx(math.sqrt(2 * 0.25**2), abs=1e-7)
    grey = torch.full((1, 3, 4, 4), 0.3, requires_grad=True)
    color_constancy_loss(grey, eps=0.0).backward()
    assert torch.isnan(grey.grad).all()  # the official loss: NaN gradients on a grey image
    grey.grad = None
    color_constancy_loss(grey, eps=1e-12).backward()
    assert torch.isfinite(grey.grad).all()


def test_spatial_consistency_symmetric_and_brightness_invariant():
    a = synthetic_dark(32, 32)
    b = a.clone()
    assert float(spatial_consistency_loss(a, b)) == 0.0
    c = a * 3
    assert float(spatial_consistency_loss(a, c)) == pytest.approx(float(spatial_consistency_loss(c, a)))
    assert float(spatial_consistency_loss(a, c)) > 0
    assert (
        float(spatial_consistency_loss(a, a + 0.2)) > 0
    )  # constant shift: only the zero-padded border changes


def test_illumination_smoothness_on_a_ramp():
    h, w = 5, 4
    ramp = torch.arange(w, dtype=torch.float32).expand(1, 1, h, w).contiguous()  # dh = 1 everywhere, dv = 0
    assert float(illumination_smoothness_loss(ramp)) == pytest.approx(2 * (h * (w - 1)) / (h * (w - 1)))
    assert float(illumination_smoothness_loss(ramp, double=False)) == pytest.approx(1.0)


def test_dce_total_uses_code_weights():
    x = synthetic_dark(32, 32)
    enhanced = x.pow(0.5)
    r = torch.randn(1, 3, 32, 32) * 0.01
    total, parts = DCELoss()(enhanced, x, r)
    w = DCELossWeights()
    assert (w.tv, w.spa, w.col, w.exp, w.exposure_level, w.exposure_patch) == (1600, 1, 5, 10, 0.6, 16)
    expected = 1600 * parts["tv"] + parts["spa"] + 5 * parts["col"] + 10 * parts["exp"]
    assert float(total) == pytest.approx(float(expected), rel=1e-6)


def test_darklighter_loss_and_centre_map():
    m = centre_weight_map(16, torch.device("cpu"), torch.float32)
    assert float(m[0, 0]) == pytest.approx(1.0) and float(m[7, 7]) == pytest.approx(math.log(math.e + 7))
    x = synthetic_dark(32, 32)
    gain = 1 + torch.randn(1, 8, 32, 32) * 0.01
    offset = torch.randn(1, 8, 32, 32) * 0.01
    total, parts = DarkLighterLoss()(x, x, gain, offset)
    assert set(parts) == {"tv", "color", "cen", "noise"} and torch.isfinite(total)
    assert float(parts["noise"]) == pytest.approx(float(offset.pow(2).sum((2, 3)).mean()))
