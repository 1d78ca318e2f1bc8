"""SiamRPN++ maths vs an independent pysot reference; crop, anchors, bad input, the identity tracker."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nighttrack.trackers import build_tracker, list_trackers, list_variants
from nighttrack.trackers.anchors import base_anchors, grid_anchors, hann_window
from nighttrack.trackers.presets import load_variant

from nighttrack.crop import get_subwindow, pad_colour
from nighttrack.errors import ConfigError, InputContractError, UnknownNameError

from .helpers import randomise, synthetic_sequence
from .reference_pysot import RefSiamRPN, ref_anchors, ref_crop, ref_window


def test_base_anchor_shapes_from_the_spec():
    got = base_anchors(8, (0.33, 0.5, 1, 2, 3), (8,))
    assert got.tolist() == [[104, 32], [88, 40], [64, 64], [40, 80], [32, 96]]


@pytest.mark.parametrize("score_size", [17, 21, 25])
def test_grid_anchors_and_window_match_loops(score_size):
    ours = grid_anchors(score_size, 8, (0.33, 0.5, 1, 2, 3), (8,))
    np.testing.assert_array_equal(ours, np.asarray(ref_anchors(score_size), np.float32))
    assert ours[:, 0].min() == -(score_size // 2) * 8
    np.testing.assert_allclose(hann_window(score_size, 5), ref_window(score_size, 5), atol=1e-12)


@pytest.mark.parametrize(
    "pos,orig,model",
    [((50.0, 40.0), 31, 31), ((3.2, 5.7), 61, 127), ((155.0, 118.0), 97, 255), ((-80, -60), 40, 64)],
)
def test_crop_equals_padded_canvas(pos, orig, model):
    frame = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    avg = frame.reshape(-1, 3).mean(axis=0)
    ours = get_subwindow(frame, pos, model, orig, pad_colour(frame, official=True))
    ref = ref_crop(frame, pos, model, orig, avg)[0].numpy().transpose(1, 2, 0)
    np.testing.assert_array_equal(ours.astype(np.float32), ref)


def test_default_pad_colour_rounds_official_truncates():
    frame = np.zeros((2, 2, 3), np.uint8)
    frame[0, 0] = (3, 3, 3)  # mean 0.75 per channel
    assert pad_colour(frame, official=True).tolist() == [0, 0, 0]
    assert pad_colour(frame).tolist() == [1, 1, 1]


@pytest.mark.parametrize("variant,preset", [("alex-narrow", None), ("alex", "search255")])
def test_boxes_equal_the_pysot_reference(variant, preset):
    torch.manual_seed(0)
    tracker = build_tracker("siamrpnpp", variant=variant, preset=preset, official=True, weights="random")
    randomise(tracker.net, seed=1)
    ref = RefSiamRPN(tracker.net, tracker.params)
    frames, boxes = synthetic_sequence(6)
    tracker.init(frames[0], boxes[0])
    ref.init(frames[0], boxes[0])
    for f in frames[1:]:
        ours = tracker.track(f)
        rbox, rscore = ref.track(f)
        np.testing.assert_allclose(ours.box, rbox, atol=1e-3)
        assert abs(ours.score - rscore) < 1e-5


def test_default_mode_fixes_the_half_pixel_shift():
    frames, boxes = synthetic_sequence(3, start=(60, 40))  # no padding: both modes crop alike
    torch.manual_seed(0)
    a = build_tracker("siamrpnpp", variant="alex-narrow", weights=None)
    b = build_tracker("siamrpnpp", variant="alex-narrow", official=True)
    b.net.load_state_dict(a.net.state_dict())
    a.init(frames[0], boxes[0])
    b.init(frames[0], boxes[0])
    a._avg = b._avg  # the other default fix (pad colour rounding) is tested separately
    for f in frames[1:]:
        ra, rb = a.track(f), b.track(f)
        np.testing.assert_allclose(np.subtract(ra.box, rb.box), [0.5, 0.5, 0, 0], atol=1e-9)


def test_registry_and_variants():
    assert {"siamrpnpp", "siamcar", "identity"} <= set(list_trackers())
    assert {"alex", "mobilev2", "r50", "alex-narrow"} <= set(list_variants("siamrpnpp"))
    assert list_variants("siamcar") == ["r50"]
    with pytest.raises(UnknownNameError, match="did you mean 'alex'"):
        build_tracker("siamrpnpp", variant="alexx")
    with pytest.raises(UnknownNameError):
        build_tracker("siamrpn_alex")


def test_presets_and_overrides_are_typed():
    assert load_variant("siamrpnpp", "alex").params.score_size == 21
    assert load_variant("siamrpnpp", "alex", "search255").params.score_size == 17
    assert load_variant("siamrpnpp", "mobilev2").params.score_size == 25
    assert load_variant("siamrpnpp", "mobilev2", "search287").params.score_size == 29
    r50 = load_variant("siamrpnpp", "r50").params
    assert (r50.penalty_k, r50.window_influence, r50.lr) == (0.05, 0.42, 0.38)
    car = load_variant("siamcar", "r50", "uav123").params
    assert (car.lr, car.penalty_k, car.window_lr) == (0.4, 0.2, 0.3)
    with pytest.raises(ConfigError, match="unknown key.*penalty"):
        load_variant("siamrpnpp", "alex", overrides={"penalty": 0.1})
    with pytest.raises(ConfigError, match="instance_size must be int"):
        load_variant("siamrpnpp", "alex", overrides={"instance_size": 255.5})
    with pytest.raises(UnknownNameError):
        load_variant("siamcar", "r50", "vot2018")


def test_wrong_base_size_is_a_clear_error():
    tracker = build_tracker("siamrpnpp", variant="alex-narrow", base_size=8)
    frames, boxes = synthetic_sequence(2)
    tracker.init(frames[0], boxes[0])
    with pytest.raises(ConfigError, match="base_size"):
        tracker.track(frames[1])


@pytest.fixture(scope="module")
def small_tracker():
    torch.manual_seed(0)
    return build_tracker("siamrpnpp", variant="alex-narrow", preset="search255")


@pytest.mark.parametrize(
    "box,match",
    [
        ((10, 10, 0, 5), "width and height"),
        ((10, 10, 5, -1), "width and height"),
        ((500, 10, 5, 5), "outside"),
        ((float("nan"), 1, 2, 3), "finite"),
    ],
)
def test_bad_init_boxes(small_tracker, box, match):
    frames, _ = synthetic_sequence(1)
    with pytest.raises(InputContractError, match=match):
        small_tracker.init(frames[0], box)


def test_frame_conversions_and_size_change(small_tracker):
    frames, boxes = synthetic_sequence(3)
    gray = frames[0][:, :, 1]
    small_tracker.init(gray, boxes[0])  # documented conversion: grayscale replicated
    bgra = np.concatenate([frames[1], np.full(frames[1].shape[:2] + (1,), 255, np.uint8)], axis=2)
    assert np.isfinite(small_tracker.track(bgra).box).all()
    with pytest.raises(InputContractError, match="differs from the first frame"):
        small_tracker.track(frames[2][:100])
    with pytest.raises(InputContractError, match="H x W x 3"):
        small_tracker.track([[1, 2, 3]])


def test_degenerate_response_keeps_last_box(small_tracker, monkeypatch):
    frames, boxes = synthetic_sequence(3)
    small_tracker.init(frames[0], boxes[0])
    first = small_tracker.track(frames[1])

    def broken(x, k):
        out = type(small_tracker.net).track(small_tracker.net, x, k)
        return {"cls": out["cls"], "loc": out["loc"] * float("nan")}

    monkeypatch.setattr(small_tracker.net, "track", broken)
    res = small_tracker.track(frames[2])
    assert res.score == 0.0 and res.box == first.box


def test_identity_tracker():
    frames, boxes = synthetic_sequence(2)
    t = build_tracker("identity")
    t.init(frames[0], boxes[0])
    assert t.track(frames[1]).box == boxes[0]
    with pytest.raises(InputContractError):
        build_tracker("identity", weights="x.pth")


ALEX_CONFIG = """
META_ARC: "siamrpn_alex_dwxcorr"
BACKBONE:
    TYPE: "alexnetlegacy"
    KWARGS:
        width_mult: 1.0
ADJUST:
    ADJUST: False
RPN:
    TYPE: 'DepthwiseRPN'
    KWARGS:
        anchor_num: 5
        in_channels: 256
        out_channels: 256
MASK:
    MASK: False
ANCHOR:
    STRIDE: 8
    RATIOS: [0.33, 0.5, 1, 2, 3]
    SCALES: [8]
    ANCHOR_NUM: 5
TRACK:
    TYPE: 'SiamRPNTracker'
    PENALTY_K: 0.16
    WINDOW_INFLUENCE: 0.40
    LR: 0.30
    EXEMPLAR_SIZE: 127
    INSTANCE_SIZE: 287
    BASE_SIZE: 0
    CONTEXT_AMOUNT: 0.5
"""


def test_pysot_config_yaml_adapter(tmp_path):
    from nighttrack.trackers.pysot_config import read_pysot_config

    path = tmp_path / "config.yaml"
    path.write_text(ALEX_CONFIG)
    ours = load_variant("siamrpnpp", "alex")
    got = read_pysot_config(path)
    assert got.params == ours.params and got.model == ours.model
    t = build_tracker("siamrpnpp", variant=str(path), lr=0.5)
    assert t.params.lr == 0.5 and t.score_size == 21
    path.write_text(ALEX_CONFIG.replace("    LR: 0.30", "    LR: 0.30\n    LRR: 1"))
    with pytest.raises(ConfigError, match="TRACK: unknown key.*LRR"):
        read_pysot_config(path)
