"""SiamCAR post-processing (trackers.md §3.5) vs a plain reference, on a stub network with fixed maps."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import torch
from nighttrack.trackers.presets import load_variant
from nighttrack.trackers.siamcar import SiamCARTracker
from torch import nn

from .helpers import synthetic_sequence


class StubCAR(nn.Module):
    """Returns random but fixed-per-call maps of the right shapes (seeded by call count)."""

    def __init__(self, size, seed=0):
        super().__init__()
        self.size, self.seed, self.calls = size, seed, 0

    def template(self, z):
        return [z]

    def track(self, x, zf):
        g = torch.Generator().manual_seed(self.seed + self.calls)
        self.calls += 1
        s = self.size
        return {
            "cls": torch.randn(1, 2, s, s, generator=g),
            "loc": torch.exp(torch.randn(1, 4, s, s, generator=g) * 0.3) * 30,
            "cen": torch.randn(1, 1, s, s, generator=g),
        }


def reference_step(state, out, p, img_shape, score_size):
    """SiamCAR's track step written plainly from the spec (official clip bound, scalar loops)."""
    cx0, cy0, w, h = state
    s_z = math.sqrt((w + 0.5 * (w + h)) * (h + 0.5 * (w + h)))
    scale_z = 127 / s_z
    S = score_size
    up = (S - 1) * 8 + 1
    cls = torch.softmax(out["cls"], 1)[0, 1].numpy()
    cen = out["cen"][0, 0].numpy()
    cen = (cen - cen.min()) / (cen.max() - cen.min())
    lrtbs = out["loc"][0].numpy()

    def sz(a, b):
        pad = (a + b) * 0.5
        return math.sqrt((a + pad) * (b + pad))

    def pen(bw, bh):
        sc = sz(bw, bh) / sz(w * scale_z, h * scale_z)
        rc = (w / h) / (bw / bh)
        return math.exp(-(max(rc, 1 / rc) * max(sc, 1 / sc) - 1) * p.penalty_k)

    hann = [0.5 - 0.5 * math.cos(2 * math.pi * k / (S - 1)) for k in range(S)]
    p_score = np.zeros((S, S), np.float32)
    hp = np.zeros((S, S), np.float32)
    for i in range(S):
        for j in range(S):
            v = pen(lrtbs[0, i, j] + lrtbs[2, i, j], lrtbs[1, i, j] + lrtbs[3, i, j]) * cls[i, j] * cen[i, j]
            p_score[i, j] = v
            hp[i, j] = v * (1 - p.window_lr) + hann[i] * hann[j] * p.window_lr
    hp_up = cv2.resize(hp, (up, up), interpolation=cv2.INTER_CUBIC)
    p_up = cv2.resize(p_score, (up, up), interpolation=cv2.INTER_CUBIC)
    cls_up = cv2.resize(cls, (up, up), interpolation=cv2.INTER_CUBIC)
    lt_up = cv2.resize(
        np.ascontiguousarray(lrtbs.transpose(1, 2, 0)), (up, up), interpolation=cv2.INTER_CUBIC
    )
    r_hp, c_hp = divmod(int(np.argmax(hp_up)), up)
    r = min(max(int(round(r_hp / (up / S))), 0), S - 1)
    c = min(max(int(round(c_hp / (up / S))), 0), S - 1)
    reg = [min(max(float(v), 12), 55) for v in lrtbs[:, r, c]]
    left, top = int(min(c_hp, reg[0]) / 2), int(min(r_hp, reg[1]) / 2)
    right, bottom = int(min(up - c_hp, reg[2]) / 2), int(min(up - r_hp, reg[3]) / 2)
    best, r_up, c_up = -1.0, 0, 0
    for i in range(max(0, r_hp - top), min(up, r_hp + bottom + 1)):
        for j in range(max(0, c_hp - left), min(up, c_hp + right + 1)):
            if p_up[i, j] > best:
                best, r_up, c_up = p_up[i, j], i, j
    off = int((p.instance_size - (S - 1) * 8) / 2)
    ncx = (c_up + off - (p.instance_size - 1) / 2) / scale_z + cx0
    ncy = (r_up + off - (p.instance_size - 1) / 2) / scale_z + cy0
    l_, t_, r_, b_ = lt_up[r_up, c_up]
    aw, ah = (l_ + r_) / scale_z, (t_ + b_) / scale_z
    lr = pen(aw, ah) * cls_up[r_up, c_up] * p.lr
    nw, nh = lr * aw + (1 - lr) * w, lr * ah + (1 - lr) * h
    H, W = img_shape
    return (min(max(ncx, 0), W), min(max(ncy, 0), H), min(max(nw, 0), W), min(max(nh, 0), H))


@pytest.mark.parametrize("preset", ["uav123", "search287"])
def test_siamcar_steps_equal_the_reference(preset):
    p = load_variant("siamcar", "r50", preset).params
    S = (p.instance_size - 127) // 8 + 9
    tracker = SiamCARTracker(StubCAR(S), p, official=True)
    assert tracker.score_size == p.score_size == S
    frames, boxes = synthetic_sequence(5)
    tracker.init(frames[0], boxes[0])
    x, y, w, h = boxes[0]
    state = (x + (w - 1) / 2, y + (h - 1) / 2, w, h)
    ref_net = StubCAR(S)
    for f in frames[1:]:
        res = tracker.track(f)
        state = reference_step(state, ref_net.track(None, None), p, f.shape[:2], S)
        cx, cy, w, h = state
        np.testing.assert_allclose(res.box, (cx - w / 2, cy - h / 2, w, h), atol=1e-3)
        assert 0 <= res.score <= 1


def test_siamcar_score_size_is_derived_by_default():
    p = load_variant("siamcar", "r50", overrides={"instance_size": 287}).params  # score_size left at 25
    assert SiamCARTracker(StubCAR(29), p).score_size == 29
    assert SiamCARTracker(StubCAR(29), p, official=True).score_size == 25  # the official quirk


def test_flat_centerness_does_not_give_nan():
    p = load_variant("siamcar", "r50").params

    class Flat(StubCAR):
        def track(self, x, zf):
            out = super().track(x, zf)
            out["cen"] = torch.zeros_like(out["cen"])
            return out

    frames, boxes = synthetic_sequence(3)
    for official in (False, True):
        t = SiamCARTracker(Flat(25), p, official=official)
        t.init(frames[0], boxes[0])
        res = t.track(frames[1])
        assert np.isfinite(res.box).all()
        if official:  # the official code divides by zero: we keep the last box, score 0
            assert res.score == 0.0


def test_siamcar_real_network_runs_one_step():
    from nighttrack.trackers import build_tracker

    torch.manual_seed(0)
    t = build_tracker("siamcar")
    frames, boxes = synthetic_sequence(2)
    t.init(frames[0], boxes[0])
    res = t.track(frames[1])
    assert np.isfinite(res.box).all() and 0 <= res.score <= 1
