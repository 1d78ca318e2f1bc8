"""The fast inference network: folded BN + fused RPN branches give the exact network's outputs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nighttrack.trackers import build_tracker
from nighttrack.trackers.fast import FusedDepthwiseRPN, optimize_for_inference

from .helpers import randomise, synthetic_sequence


@pytest.mark.parametrize("variant", ["alex-narrow", "mobilev2"])
def test_fast_network_equals_exact_network(variant):
    torch.manual_seed(0)
    t = build_tracker("siamrpnpp", variant=variant, weights="random")
    net = randomise(t.net, seed=2)
    fast = optimize_for_inference(net)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fast.modules())
    assert any(isinstance(m, FusedDepthwiseRPN) for m in fast.modules())
    size = t.params.instance_size
    z, x = torch.rand(1, 3, 127, 127) * 255, torch.rand(1, 3, size, size) * 255
    with torch.no_grad():
        a = net.track(x, net.template(z))
        b = fast.track(x.contiguous(memory_format=torch.channels_last), fast.template(z))
    for k in a:
        torch.testing.assert_close(b[k], a[k], rtol=1e-4, atol=1e-4 * float(a[k].abs().max()))


def test_fast_tracker_fp32_boxes_and_bf16_runs():
    frames, boxes = synthetic_sequence(5)
    torch.manual_seed(0)
    exact = build_tracker("siamrpnpp", variant="alex-narrow", weights="random")
    randomise(exact.net, seed=3)
    torch.manual_seed(0)
    fast = build_tracker("siamrpnpp", variant="alex-narrow", fast=True)
    fast.net = optimize_for_inference(exact.net)
    bf16 = build_tracker("siamrpnpp", variant="alex-narrow", fast=True, precision="bf16")
    for t in (exact, fast, bf16):
        t.init(frames[0], boxes[0])
    for f in frames[1:]:
        a, b, c = exact.track(f), fast.track(f), bf16.track(f)
        np.testing.assert_allclose(b.box, a.box, atol=1e-2)
        assert np.isfinite(c.box).all() and 0 <= c.score <= 1
