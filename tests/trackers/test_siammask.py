"""SiamMask: official keys and counts, strict loading, the refine windows, the tracker against a loop
reference of pysot's SiamMaskTracker (official mode), the mask geometry, the box modes, the mask loss."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import torch
import torch.nn.functional as F
from nighttrack.trackers import TRACKERS, build_tracker, list_presets, list_variants
from nighttrack.trackers.factory import build_network
from nighttrack.trackers.presets import load_variant
from nighttrack.trackers.siammask import (
    MaskParams,
    box_corners,
    mask_polygon,
    mask_to_frame,
    polygon_box,
)
from nighttrack.trackers.targets_mask import (
    iou_measure,
    mask_label,
    mask_positions,
    mask_weight,
    mask_windows,
    select_mask_logistic_loss,
)

from nighttrack.crop import crop_window
from nighttrack.errors import ConfigError
from nighttrack.weights import load_weights

from .helpers import synthetic_sequence
from .reference_siammask import RefSiamMask, calibrate, ref_axis_aligned, ref_refine

NARROW = "r50-l3-narrow"
_CACHE: dict = {}


def _narrow():
    if "net" not in _CACHE:
        torch.manual_seed(0)
        _CACHE["net"] = build_network("siammask", load_variant("siammask", NARROW).model).eval()
    return _CACHE["net"]


# -- network ---------------------------------------------------------------------------------------------
def test_official_counts_keys_and_shapes():
    # a CPU build (about 1 s); on the meta device the first normal_ imports torch._dynamo (over 10 s)
    net = build_network("siammask", load_variant("siammask", "r50-l3").model)
    state = net.state_dict()
    assert len(state) == 356 and sum(k.endswith("num_batches_tracked") for k in state) == 53
    assert sum(p.numel() for p in net.parameters()) == 21_482_052  # trackers.md §2.7 / §2.9
    assert {k.split(".")[0] for k in state} == {"backbone", "neck", "rpn_head", "mask_head", "refine_head"}
    assert not any(k.startswith("backbone.layer4") for k in state)
    shapes = {
        "backbone.layer3.0.downsample.0.weight": (1024, 512, 3, 3),
        "neck.downsample.downsample.0.weight": (256, 1024, 1, 1),
        "rpn_head.cls.head.3.weight": (10, 256, 1, 1),
        "rpn_head.loc.head.3.bias": (20,),
        "mask_head.conv_kernel.0.weight": (256, 256, 3, 3),
        "mask_head.head.3.weight": (3969, 256, 1, 1),
        "refine_head.v0.0.weight": (16, 64, 3, 3),
        "refine_head.v2.2.weight": (32, 128, 3, 3),
        "refine_head.h0.2.weight": (4, 4, 3, 3),
        "refine_head.deconv.weight": (256, 32, 15, 15),
        "refine_head.post2.weight": (1, 4, 3, 3),
    }
    for key, shape in shapes.items():
        assert tuple(state[key].shape) == shape, key
    assert list(_narrow().state_dict()) == list(state)  # the narrow network: the same keys


@pytest.mark.parametrize("container", ["bare", "module", "snapshot"])
def test_strict_load_of_pysot_containers(tmp_path, container):
    net = _narrow()
    g = torch.Generator().manual_seed(1)
    state = {
        k: torch.randn(v.shape, generator=g) if v.is_floating_point() else v
        for k, v in net.state_dict().items()
    }
    if container == "bare":
        obj = {k: v for k, v in state.items() if "num_batches" not in k}  # and without the counters
    elif container == "module":
        obj = {f"module.{k}": v for k, v in state.items()}
    else:
        obj = {"epoch": 20, "state_dict": {f"module.{k}": v for k, v in state.items()}, "optimizer": {}}
    torch.save(obj, tmp_path / "model.pth")
    fresh = build_network("siammask", load_variant("siammask", NARROW).model)
    load_weights(fresh, tmp_path / "model.pth", TRACKERS.entry("siammask"))
    assert torch.equal(fresh.state_dict()["refine_head.deconv.weight"], state["refine_head.deconv.weight"])


def test_network_outputs_and_refine_windows():
    net = _narrow()
    g = torch.Generator().manual_seed(0)
    z, x = torch.rand(1, 3, 127, 127, generator=g) * 255, torch.rand(1, 3, 255, 255, generator=g) * 255
    with torch.no_grad():
        out = net.track(x, net.template(z))
        assert tuple(out["cls"].shape) == (1, 10, 25, 25) and tuple(out["loc"].shape) == (1, 20, 25, 25)
        assert tuple(out["corr"].shape) == (1, 32, 25, 25)
        assert [tuple(f.shape[1:]) for f in out["features"]] == [(8, 125, 125), (32, 63, 63), (64, 31, 31)]
        for i, j in [(0, 0), (24, 24), (3, 17), (12, 12)]:  # corners read the zero padding
            ours = net.refine(out, i, j).reshape(127, 127)
            torch.testing.assert_close(ours, ref_refine(net.refine_head, out["features"], out["corr"], i, j))
    # training form: coarse logits everywhere, refined ones at the given cells; the mask loss reaches both
    pos = torch.tensor([[0, 12, 12], [0, 13, 11]])
    train = net.train()
    res = train(z, x, pos)
    assert tuple(res["coarse"].shape) == (1, 3969, 25, 25) and tuple(res["mask"].shape) == (2, 127 * 127)
    label = torch.from_numpy(mask_label(np.pad(np.ones((60, 40)), ((90, 105), (100, 115)))))[None]
    weight = torch.zeros(1, 1, 25, 25)
    weight[0, 0, 12, 12] = weight[0, 0, 13, 11] = 1
    loss = (
        select_mask_logistic_loss(res["mask"], label, weight)[0]
        + select_mask_logistic_loss(res["coarse"], label, weight)[0]
    )
    loss.backward()
    assert float(train.refine_head.post2.weight.grad.abs().sum()) > 0
    assert float(train.mask_head.head[3].weight.grad.abs().sum()) > 0
    net.zero_grad(set_to_none=True)
    net.eval()


# -- tracker -------------------------------------------------------------------------------------------
def _calibrated_tracker(frames, boxes, **kwargs):
    torch.manual_seed(0)
    tracker = build_tracker("siammask", variant=NARROW, weights="random", precision="fp32", **kwargs)
    x, y, w, h = boxes[0]
    c = (x + (w - 1) / 2, y + (h - 1) / 2)
    crop = [
        cv2.resize(frames[0][int(c[1]) - 30 : int(c[1]) + 30, int(c[0]) - 30 : int(c[0]) + 30], (s, s))
        for s in (127, 255)
    ]
    z, xs = (torch.from_numpy(p.transpose(2, 0, 1)[None].astype(np.float32)) for p in crop)
    calibrate(tracker.net, z, xs, tracker.params.mask_threshold)
    return tracker


def test_official_boxes_equal_the_pysot_reference():
    frames, boxes = synthetic_sequence(5, start=(40.0, 40.0))
    tracker = _calibrated_tracker(frames, boxes, official=True, preset="rotated")
    ref = RefSiamMask(tracker.net, tracker.params)
    tracker.init(frames[0], boxes[0])
    ref.init(frames[0], boxes[0])
    found = []
    for f in frames[1:]:
        ours = tracker.track(f)
        bbox, poly, score, mask = ref.track(f)
        np.testing.assert_allclose(tracker.rpn_box, bbox, atol=1e-3)
        np.testing.assert_allclose(tracker.polygon.reshape(-1), poly, atol=1e-3)
        np.testing.assert_allclose(ours.box, ref_axis_aligned(poly), atol=1e-3)
        np.testing.assert_allclose(tracker.mask, mask, atol=1e-5)
        assert abs(ours.score - score) < 1e-5
        found.append(tracker.mask_found)
    assert any(found)  # the mask path (contour, rectangle) was exercised, not only the fallback


def test_the_default_box_is_the_rpn_box_of_the_ope_protocol_and_rotated_is_an_option():
    for variant in list_variants("siammask"):
        assert load_variant("siammask", variant).params.box_mode == "rpn"  # pysot tools/test.py on OPE
        for preset in ("pysot", "ope"):
            assert load_variant("siammask", variant, preset).params.box_mode == "rpn"
        assert load_variant("siammask", variant, "rotated").params.box_mode == "rotated"
    assert MaskParams().box_mode == "rpn"
    frames, boxes = synthetic_sequence(3, start=(40.0, 40.0))
    a = _calibrated_tracker(frames, boxes, preset="rotated")
    b = build_tracker("siammask", variant=NARROW, weights="random", precision="fp32")  # the default
    b.net.load_state_dict(a.net.state_dict())
    assert a.params.box_mode == "rotated" and b.params.box_mode == "rpn"
    assert build_tracker(
        "siammask", variant=NARROW, weights="random", box_mode="rotated"
    ).params.box_mode == ("rotated")
    a.init(frames[0], boxes[0])
    b.init(frames[0], boxes[0])
    for f in frames[1:]:
        ra, rb = a.track(f), b.track(f)
        assert rb.box == b.rpn_box == a.rpn_box and ra.score == rb.score  # the mask never feeds back
        if a.mask_found:
            assert ra.box == polygon_box(a.polygon)
        else:
            assert ra.box == a.rpn_box
    with pytest.raises(ConfigError, match="box_mode"):
        build_tracker("siammask", variant=NARROW, weights="random", box_mode="mask")


def test_variants_presets_and_row():
    assert list_variants("siammask") == ["r50-l3", NARROW]
    p = load_variant("siammask", "r50-l3").params
    assert isinstance(p, MaskParams) and p.score_size == 25
    assert (p.penalty_k, p.window_influence, p.lr, p.instance_size, p.stride, p.mask_threshold) == (
        0.10,
        0.41,
        0.32,
        255,
        8,
        0.15,
    )
    assert MaskParams().mask_threshold == 0.30  # pysot config.py's default; 0.15 is siammask_r50_l3's
    assert {"pysot", "ope", "cgdenoiser", "snot", "rotated"} <= set(list_presets("siammask", "r50-l3"))
    entry = TRACKERS.entry("siammask")
    assert entry.official_order == "cgdenoiser-other"
    assert [w.name for w in entry.weights] == ["siammask/r50-l3-pysot"] and "MODEL_ZOO" in entry.weights[
        0
    ].url


# -- mask geometry ------------------------------------------------------------------------------------------
def test_mask_to_frame_default_and_official():
    p = MaskParams()
    center = np.array([100.3, 80.6])
    xmin, ymin, _, _ = crop_window(center, 255)
    m = mask_to_frame(center, 255, 5, 7, p, (200, 300))  # the crop at scale 1: an integer shift
    np.testing.assert_allclose(m, [[1, 0, xmin + 8 * 7 - 32], [0, 1, ymin + 8 * 5 - 32]])
    xmin, ymin, _, _ = crop_window(center, 510)
    m = mask_to_frame(center, 510, 0, 0, p, (200, 300))  # scale 2: search pixel q covers xmin + 2q, +1
    np.testing.assert_allclose(m, [[2, 0, xmin - 64 + 0.5], [0, 2, ymin - 64 + 0.5]])
    m = mask_to_frame(center, 255, 5, 7, p, (200, 300), official=True)
    w, h = 300, 200
    np.testing.assert_allclose(m[0], [(w - 1) / w, 0, (w - 1) / w * (center[0] - 127.5 + 24)])
    np.testing.assert_allclose(m[1], [0, (h - 1) / h, (h - 1) / h * (center[1] - 127.5 + 8)])


def test_mask_polygon_and_polygon_box():
    mask = np.zeros((60, 80), np.float32)
    mask[5:15, 10:30] = 0.9  # 20 x 10 px: contour through the border pixel centres
    poly = mask_polygon(mask, 0.15, 100.0)
    assert sorted(map(tuple, poly.round(3).tolist())) == [(10, 5), (10, 14), (29, 5), (29, 14)]
    assert polygon_box(poly) == (10.0, 5.0, 20.0, 10.0)
    assert mask_polygon(mask, 0.95, 100.0) is None  # nothing above the threshold
    assert mask_polygon(mask, 0.15, 200.0) is None  # contour area 171 <= 200
    rotated = np.zeros((100, 100), np.float32)
    corners = np.array([[50, 20], [80, 50], [50, 80], [20, 50]], np.int32)  # a square turned 45 degrees
    cv2.fillPoly(rotated, [corners], 1.0)
    box = polygon_box(mask_polygon(rotated, 0.5, 100.0))
    side = math.hypot(30, 30) + 1  # same area as the turned square, same centre
    np.testing.assert_allclose(box, (50 - (side - 1) / 2, 50 - (side - 1) / 2, side, side), atol=0.6)
    center, size = np.array([40.0, 30.0]), np.array([21.0, 11.0])
    assert polygon_box(box_corners(center, size)) == (30.0, 25.0, 21.0, 11.0)  # round trip, default
    assert polygon_box(box_corners(center, size, official=True)) == (29.5, 24.5, 22.0, 12.0)  # +1 px quirk
    assert polygon_box(np.zeros((4, 2))) is None


# -- mask targets and loss -------------------------------------------------------------------------------
def test_mask_windows_follow_the_cells_and_pad_with_background():
    label = -torch.ones(1, 1, 11, 11)
    label[0, 0, 3, 6] = 1  # one target pixel at (row 3, col 6)
    win = mask_windows(label, output_size=6, stride=2, exemplar_size=5, base_size=2).reshape(6, 6, 5, 5)
    for r in range(6):
        for c in range(6):
            y0, x0 = (r - 1) * 2, (c - 1) * 2  # window start: ((r, c) - base / 2) * stride
            for v in range(5):
                for u in range(5):
                    y, x = y0 + v, x0 + u
                    inside = 0 <= y < 11 and 0 <= x < 11
                    expected = float(label[0, 0, y, x]) if inside else -1.0
                    assert float(win[r, c, v, u]) == expected
    with pytest.raises(ValueError, match="windows per side"):
        mask_windows(label, output_size=7, stride=2, exemplar_size=5, base_size=2)


def test_base_size_0_windows_are_foolwoods_unfold():
    g = torch.Generator().manual_seed(0)
    label = torch.where(torch.rand(2, 1, 143, 143, generator=g) > 0.5, 1.0, -1.0)
    ref = F.unfold(label, (127, 127), stride=8).transpose(1, 2).reshape(-1, 127 * 127)
    torch.testing.assert_close(mask_windows(label, 3, 8, 127, 0), ref)


def test_logistic_loss_hand_values():
    label = -torch.ones(1, 1, 11, 11)
    label[0, 0, 2:7, 2:7] = 1
    weight = torch.zeros(1, 1, 6, 6)
    weight[0, 0, 2, 2] = weight[0, 0, 3, 1] = 1
    kw = {"stride": 2, "base_size": 2, "exemplar_size": 5}
    loss, *_ = select_mask_logistic_loss(torch.zeros(2, 25), label, weight, **kw)
    assert abs(float(loss) - math.log(2)) < 1e-6  # logits 0: log(1 + e^0) per pixel
    windows = mask_windows(label, 6, **kw)[[2 * 6 + 2, 3 * 6 + 1]]
    loss, iou, iou5, iou7 = select_mask_logistic_loss(20 * windows, label, weight, **kw)
    assert float(loss) < 1e-8 and float(iou) == float(iou5) == float(iou7) == 1.0
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 25, generator=g)
    loss, *_ = select_mask_logistic_loss(logits, label, weight, **kw)
    expected = np.mean(np.log1p(np.exp(-(windows * logits).numpy())))
    assert abs(float(loss) - expected) < 1e-6
    # coarse logits: the selected cells' 3 x 3 maps, upsampled with aligned corners to 5 x 5
    coarse = torch.randn(1, 9, 6, 6, generator=g)
    loss, *_ = select_mask_logistic_loss(coarse, label, weight, coarse_size=3, **kw)
    up = [
        F.interpolate(
            coarse[:, :, r, c].reshape(1, 1, 3, 3), size=(5, 5), mode="bilinear", align_corners=True
        )
        for r, c in [(2, 2), (3, 1)]
    ]
    expected = F.soft_margin_loss(torch.cat(up).reshape(2, 25), windows)
    assert abs(float(loss) - float(expected)) < 1e-6
    empty = torch.zeros(2, 25, requires_grad=True)
    zero, *_ = select_mask_logistic_loss(empty, label, torch.zeros(1, 1, 6, 6), **kw)
    zero.backward()  # no positive cell: a zero loss that keeps the graph
    assert float(zero.detach()) == 0.0 and empty.grad is not None


def test_mask_weight_positions_and_iou():
    cls = -np.ones((5, 4, 4), np.int64)
    cls[2, 1, 3] = 1
    cls[0, 2, 0] = 1
    cls[1, 0, 0] = 0
    w = mask_weight(cls)
    assert w.shape == (1, 4, 4) and w.sum() == 2 and w[0, 1, 3] == w[0, 2, 0] == 1
    assert mask_weight(cls, has_mask=False).sum() == 0
    pos = mask_positions(torch.from_numpy(np.stack([w, w])))
    assert pos.tolist() == [[0, 1, 3], [0, 2, 0], [1, 1, 3], [1, 2, 0]]
    assert mask_label(np.array([[0.2, 0.7]])).tolist() == [[[-1.0, 1.0]]]
    pred = torch.tensor([[1.0, 1.0, -1.0, -1.0], [1.0, -1.0, -1.0, -1.0]])
    label = torch.tensor([[1.0, -1.0, -1.0, -1.0], [1.0, -1.0, -1.0, -1.0]])
    iou, iou5, iou7 = iou_measure(pred, label)
    assert (float(iou), float(iou5), float(iou7)) == (0.75, 0.5, 0.5)
