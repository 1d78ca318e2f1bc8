"""The response map every pysot-style tracker exposes after ``track``: ``last_response`` (the S x S
score before the motion priors), ``last_window`` and ``response_on_crop`` (the map on the crop's grid)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nighttrack.trackers import build_tracker
from nighttrack.trackers.presets import load_variant
from nighttrack.trackers.siamcar import SiamCARTracker

from nighttrack.crop import context_size

from .helpers import synthetic_sequence
from .test_siamcar import StubCAR


def _softmax_fg(cls: np.ndarray, anchors: int) -> np.ndarray:
    """Foreground probability per anchor: channels [0, A) background, [A, 2A) foreground (pysot)."""
    bg, fg = cls[:anchors], cls[anchors:]
    return 1.0 / (1.0 + np.exp(bg - fg))


def test_siamrpn_response_is_the_foreground_score_max_over_anchors():
    tracker = build_tracker("siamrpnpp", variant="alex-narrow", weights="random")
    seen = {}
    track = tracker.net.track

    def spy(x, zf):
        out = track(x, zf)
        seen["cls"] = out["cls"].float()[0].numpy().copy()
        return out

    tracker.net.track = spy
    frames, boxes = synthetic_sequence(3)
    assert tracker.last_response is None and tracker.response_on_crop() is None
    tracker.init(frames[0], boxes[0])
    for frame in frames[1:]:
        tracker.track(frame)
        expected = _softmax_fg(seen["cls"], tracker.anchor_num).max(axis=0)
        assert tracker.last_response.shape == (tracker.score_size, tracker.score_size)
        np.testing.assert_allclose(tracker.last_response, expected, rtol=1e-5, atol=1e-6)
    # the window is where the search crop was cut: around the previous centre, the context side x 255/127
    p = tracker.params
    cx, cy, side = tracker.last_window
    assert side == round(
        context_size(*tracker._last[1], p.context_amount) * p.instance_size / p.exemplar_size
    )
    np.testing.assert_allclose((cx, cy), tracker._last[0])
    tracker.init(frames[0], boxes[0])  # a new sequence forgets the last one's response
    assert tracker.last_response is None and tracker.last_window is None


def test_response_on_crop_puts_each_cell_at_its_crop_pixel():
    tracker = build_tracker("siamrpnpp", variant="alex-narrow", weights="random")
    p, s = tracker.params, tracker.score_size
    rng = np.random.default_rng(0)
    tracker.last_response = rng.random((s, s)).astype(np.float32)
    crop = tracker.response_on_crop()
    assert crop.shape == (p.instance_size, p.instance_size) and crop.dtype == np.float32
    first = (p.instance_size - 1) / 2 - (s - 1) / 2 * p.stride  # pysot's anchor grid, centred
    pixels = np.round(first + p.stride * np.arange(s)).astype(int)
    np.testing.assert_allclose(crop[np.ix_(pixels, pixels)], tracker.last_response, atol=1e-6)
    inside = slice(pixels[0], pixels[-1] + 1)
    assert np.isfinite(crop[inside, inside]).all()
    assert np.isnan(crop[: pixels[0]]).all() and np.isnan(crop[:, pixels[-1] + 1 :]).all()
    mid = crop[pixels[0], pixels[0] + p.stride // 2]  # halfway between two cells: their mean
    assert np.isclose(mid, tracker.last_response[0, :2].mean(), atol=1e-6)


def test_siamcar_response_is_cls_times_normalised_centerness():
    p = load_variant("siamcar", "r50").params
    s = (p.instance_size - 127) // 8 + 9
    tracker = SiamCARTracker(StubCAR(s), p)
    frames, boxes = synthetic_sequence(3)
    tracker.init(frames[0], boxes[0])
    reference = StubCAR(s)
    for frame in frames[1:]:
        tracker.track(frame)
        out = reference.track(None, None)
        cls = torch.softmax(out["cls"], 1)[0, 1].numpy()
        cen = out["cen"][0, 0].numpy()
        cen = (cen - cen.min()) / (cen.max() - cen.min())
        np.testing.assert_allclose(tracker.last_response, cls * cen, rtol=1e-5, atol=1e-6)
    crop = tracker.response_on_crop()
    offset = int((p.instance_size - (s - 1) * p.stride) / 2)  # SiamCAR's own cell -> crop pixel offset
    pixels = offset + p.stride * np.arange(s)
    np.testing.assert_allclose(crop[np.ix_(pixels, pixels)], tracker.last_response, atol=1e-6)


@pytest.mark.parametrize(("name", "variant"), [("siamgat", "tiny"), ("siammask", "r50-l3-narrow")])
def test_the_other_trackers_expose_their_response(name, variant):
    torch.manual_seed(0)
    tracker = build_tracker(name, variant=variant, weights="random")
    frames, boxes = synthetic_sequence(2)
    tracker.init(frames[0], boxes[0])
    tracker.track(frames[1])
    s = tracker.score_size
    assert tracker.last_response.shape == (s, s) and np.isfinite(tracker.last_response).all()
    on_crop = tracker.response_on_crop()
    assert on_crop.shape == (tracker.params.instance_size,) * 2


def test_siamgat_response_sits_on_its_own_grid():
    torch.manual_seed(0)
    tracker = build_tracker("siamgat", variant="tiny", weights="random")
    frames, boxes = synthetic_sequence(2)
    tracker.init(frames[0], boxes[0])
    tracker.track(frames[1])
    on_crop = tracker.response_on_crop()
    p, s = tracker.params, tracker.score_size
    first = p.offset  # cell 0 at 45, cell S-1 at 45 + 8 (S - 1)
    assert np.isnan(on_crop[first - 1, first]) and not np.isnan(on_crop[first, first])
    last = first + (s - 1) * p.stride
    np.testing.assert_allclose(on_crop[last, last], tracker.last_response[-1, -1], rtol=1e-5)
