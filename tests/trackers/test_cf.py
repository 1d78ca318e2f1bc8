"""Correlation-filter trackers (CSRT, KCF, MOSSE from OpenCV contrib) and the chain in front of them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nighttrack.crop import process_region, region_rect, working_size
from nighttrack.errors import ConfigError, InputContractError
from nighttrack.pipeline import RunSpec

cv2 = pytest.importorskip("cv2")
if not hasattr(cv2, "TrackerCSRT_Params"):
    pytest.skip("OpenCV without the contrib tracking module", allow_module_level=True)

from nighttrack.trackers import build_tracker  # noqa: E402
from nighttrack.trackers.cf import (  # noqa: E402
    CSRTOptions,
    KCFOptions,
    appearance_score,
    grey_patch,
)


def _scene(n=8, step=3):
    """A smooth textured 40 x 30 target moving ``step`` px right per frame on a dim, smooth background."""
    yy, xx = np.mgrid[0:240, 0:320]
    bg = (20 + 10 * np.sin(xx / 17.0) * np.cos(yy / 23.0)).astype(np.uint8)
    bg = np.repeat(bg[..., None], 3, axis=2)
    ty, tx = np.mgrid[0:30, 0:40]
    target = np.stack([90 + 60 * np.sin(tx / 4.0), 90 + 60 * np.cos(ty / 3.0), 120 + 0 * tx], -1).astype(
        np.uint8
    )
    frames, boxes = [], []
    for i in range(n):
        f = bg.copy()
        x = 100 + step * i
        f[80:110, x : x + 40] = target
        frames.append(f)
        boxes.append((x, 80, 40, 30))
    return frames, boxes


def _run(tracker, frames, box):
    tracker.init(frames[0], box)
    return [tracker.track(f) for f in frames[1:]]


def test_options_are_opencvs_defaults():
    """The options dataclasses hold OpenCV's own defaults (written once, here; checked against OpenCV)."""
    from nighttrack.trackers.cf import opencv_fields

    for cls, params in ((CSRTOptions, cv2.TrackerCSRT_Params()), (KCFOptions, cv2.TrackerKCF_Params())):
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}
        names = opencv_fields(cls)
        assert names and all(hasattr(params, n) for n in names), cls  # every one is OpenCV's
        for name in names:
            assert getattr(params, name) == pytest.approx(defaults[name]), name


@pytest.mark.parametrize("name", ["csrt", "kcf"])
def test_cf_trackers_follow_a_moving_target_deterministically(name):
    frames, boxes = _scene()
    first = _run(build_tracker(name), frames, boxes[0])
    again = _run(build_tracker(name), frames, boxes[0])
    assert [r.box for r in first] == [r.box for r in again]  # deterministic
    x, y, w, h = first[-1].box
    assert abs(x + w / 2 - (boxes[-1][0] + 20)) < 6 and abs(y + h / 2 - 95) < 6
    assert all(0.0 <= r.score <= 1.0 for r in first) and first[-1].score > 0.5


def test_options_reach_opencv_and_bad_ones_are_one_line_errors(monkeypatch):
    from nighttrack.trackers import cf

    made = {}
    real = cv2.TrackerCSRT

    class Spy:
        Params = real.Params

        @staticmethod
        def create(params):
            made["params"] = params
            return real.create(params)

    frames, boxes = _scene(n=2)
    monkeypatch.setattr(cv2, "TrackerCSRT", Spy)
    build_tracker("csrt", padding=2.0, filter_lr=0.1, number_of_scales=5, use_color_names=False).init(
        frames[0], boxes[0]
    )
    p = made["params"]
    assert (p.padding, p.number_of_scales, p.use_color_names) == (2.0, 5, False)
    assert p.filter_lr == pytest.approx(0.1)
    monkeypatch.undo()
    real_kcf = cv2.TrackerKCF

    class SpyKCF:
        Params = real_kcf.Params

        @staticmethod
        def create(params):
            made["kcf"] = params
            return real_kcf.create(params)

    monkeypatch.setattr(cv2, "TrackerKCF", SpyKCF)
    assert cf.KINDS["kcf"](KCFOptions(interp_factor=0.2, compressed_size=3)) is not None
    assert made["kcf"].interp_factor == pytest.approx(0.2) and made["kcf"].compressed_size == 3
    monkeypatch.undo()
    with pytest.raises(ConfigError, match="padding"):
        build_tracker("csrt", paddin=2)
    with pytest.raises(InputContractError, match="no variant, weights or preset"):
        build_tracker("mosse", weights="x.pth")
    with pytest.raises(InputContractError, match="chain_region"):
        build_tracker("csrt", chain_region="crop")


def test_a_failed_update_keeps_the_last_box_with_score_zero():
    frames, boxes = _scene(n=3)
    tracker = build_tracker("csrt")
    tracker.init(frames[0], boxes[0])

    class Lost:
        def update(self, frame):
            return False, (0, 0, 0, 0)

    tracker._cv = Lost()
    result = tracker.track(frames[1])
    assert result.score == 0.0 and result.box == tuple(float(v) for v in boxes[0])
    with pytest.raises(InputContractError, match="before init"):
        build_tracker("kcf").track(frames[0])


def test_appearance_score():
    frames, boxes = _scene(n=1)
    ref = grey_patch(frames[0], boxes[0])
    assert appearance_score(ref, ref) == pytest.approx(1.0)
    assert appearance_score(ref, 255 - ref) == 0.0  # anti-correlated: clipped to 0
    assert appearance_score(ref, None) == 0.0 and appearance_score(ref, np.zeros_like(ref)) == 0.0
    assert grey_patch(frames[0], (500, 500, 10, 10)) is None


def test_chain_runs_on_the_window_or_on_the_frame_and_the_first_frame_too():
    frames, boxes = _scene(n=3)
    for region in ("window", "frame"):
        spec = RunSpec(tracker="csrt", enhancer="gamma", tracker_options={"chain_region": region})
        tracker = spec.build_tracker()
        tracker.init(frames[0], boxes[0])
        first = tracker.last_view.copy()
        tracker.track(frames[1])
        x0, y0, x1, y1 = tracker.last_window
        changed = tracker.last_view.astype(int) != frames[1].astype(int)
        assert first.mean() > frames[0].mean() + 10  # the first frame is processed too
        if region == "frame":
            assert (x0, y0, x1, y1) == (0, 0, 320, 240)
        else:
            assert (x0, y0, x1, y1) == region_rect(boxes[0], frames[0].shape, 3.0)  # around the last box
            outside = changed.copy()
            outside[y0:y1, x0:x1] = False
            assert not outside.any() and changed[y0:y1, x0:x1].mean() > 0.5
    plain = build_tracker("csrt")
    plain.init(frames[0], boxes[0])
    assert plain.last_view is frames[0]  # no chain: the frame itself


def test_region_rect_grows_by_sqrt_area_and_clips():
    assert region_rect((100, 100, 20, 80), (480, 640), 0.0) == (100, 100, 120, 180)
    x0, y0, x1, y1 = region_rect((100, 100, 20, 80), (480, 640), 1.0)  # + 40 px on w and h
    assert (x1 - x0, y1 - y0) == (60, 120) and (x0 + x1) / 2 == 110 and (y0 + y1) / 2 == 140
    assert region_rect((0, 0, 20, 20), (50, 60), 3.0) == (0, 0, 50, 50)  # -30..50 clipped to the frame
    assert region_rect((-100, -100, 5, 5), (50, 60), 1.0)[:2] == (0, 0)


def test_process_region_round_trip_and_paste_back():
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 255, (60, 80, 3), dtype=np.uint8)
    rect = (10, 5, 50, 45)
    same = process_region(frame, rect, 0, lambda img: img)
    assert np.array_equal(same, frame) and same is not frame
    seen = []
    out = process_region(frame, rect, 20, lambda img: seen.append(img.shape) or 255 - img)
    assert seen == [(20, 20, 3)] and working_size(40, 40, 20) == (20, 20)  # the stage's working size
    assert np.array_equal(out[:5], frame[:5]) and np.array_equal(out[:, 50:], frame[:, 50:])  # outside kept
    smooth = np.full_like(frame, 100)
    back = process_region(smooth, rect, 20, lambda img: img)
    assert np.array_equal(back, smooth)  # resize down and back: a flat region comes back exact
    assert working_size(100, 50, 64) == (64, 32)
    with pytest.raises(ValueError, match="expected"):
        process_region(frame, rect, 20, lambda img: img[:5])


def test_set_threads_sets_opencvs_threads_too():
    import torch

    from nighttrack.executors import set_threads

    before = (torch.get_num_threads(), cv2.getNumThreads())
    try:
        set_threads(1)
        assert torch.get_num_threads() == 1 and cv2.getNumThreads() == 1
    finally:
        torch.set_num_threads(before[0])
        cv2.setNumThreads(before[1])


def test_cf_trackers_take_frames_as_the_siamese_trackers_do():
    """The one frame rule of every tracker (checks.tracker_frame): a grey frame is converted, a frame of
    another size than the first is refused in one line."""
    frames, boxes = _scene(n=3)
    tracker = build_tracker("csrt")
    tracker.init(cv2.cvtColor(frames[0], cv2.COLOR_BGR2GRAY), boxes[0])
    assert np.isfinite(tracker.track(frames[1]).box).all()
    with pytest.raises(InputContractError, match="differs from the first frame's"):
        tracker.track(frames[2][:-8])
