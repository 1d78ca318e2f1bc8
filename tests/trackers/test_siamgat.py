"""SiamGAT: official keys and counts, the template mask, the graph attention, the tracker against a loop
reference (``reference_siamgat.py``), strict loading of official containers, targets and losses."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nighttrack.trackers import TRACKERS, build_tracker
from nighttrack.trackers.backbones.googlenet import template_mask
from nighttrack.trackers.factory import build_network
from nighttrack.trackers.heads.gat import GraphAttentionUnion
from nighttrack.trackers.presets import load_variant
from nighttrack.trackers.siamgat import SiamGATTracker, template_roi
from nighttrack.trackers.targets_gat import gat_locations, gat_losses, gat_target
from torch import nn

from nighttrack.errors import CheckpointMismatchError, ConfigError
from nighttrack.weights import load_weights, save_state_dict

from .helpers import randomise, synthetic_sequence
from .reference_siamgat import ref_attention, ref_mask, ref_step, ref_track_sequence

#: The official siamgat_googlenet ModelBuilder, built with random weights [RUN, this branch's report].
FULL_ENTRIES, FULL_NBT, FULL_PARAMS = 483, 73, 14_233_831
SHAPES = {
    "backbone.Conv2d_1a_3x3.conv.weight": (32, 3, 3, 3),
    "backbone.Conv2d_4a_3x3.bn.running_var": (192,),
    "backbone.Mixed_5b.branch_pool.conv.weight": (32, 192, 1, 1),
    "backbone.Mixed_6a.branch3x3.conv.weight": (384, 288, 3, 3),
    "backbone.Mixed_6e.branch7x7dbl_5.conv.weight": (192, 192, 1, 7),
    "backbone.channel_reduce.0.weight": (256, 768, 1, 1),
    "backbone.channel_reduce.0.bias": (256,),
    "backbone.channel_reduce.1.running_mean": (256,),
    "attention.support.weight": (256, 256, 1, 1),
    "attention.support.bias": (256,),
    "attention.query.bias": (256,),
    "attention.g.0.weight": (256, 256, 1, 1),
    "attention.g.1.running_var": (256,),
    "attention.fi.0.weight": (256, 512, 1, 1),
    "attention.fi.1.weight": (256,),
    "car_head.cls_tower.9.weight": (256, 256, 3, 3),
    "car_head.cls_logits.weight": (2, 256, 3, 3),
    "car_head.bbox_pred.bias": (4,),
    "car_head.centerness.weight": (1, 256, 3, 3),
}


def _tiny(seed=0):
    torch.manual_seed(seed)
    net = build_network("siamgat", load_variant("siamgat", "tiny").model)
    randomise(net, seed)
    with torch.no_grad():  # maps that vary (the official init gives nearly flat ones)
        for m in net.car_head.modules():
            if isinstance(m, nn.Conv2d):
                m.weight.normal_(0, 0.1)
    return net.eval()


def test_full_network_has_the_official_keys_and_counts():
    net = build_network("siamgat", load_variant("siamgat").model)
    state = net.state_dict()
    assert len(state) == FULL_ENTRIES
    assert sum(k.endswith("num_batches_tracked") for k in state) == FULL_NBT
    assert sum(p.numel() for p in net.parameters()) == FULL_PARAMS
    assert {k.split(".")[0] for k in state} == {"backbone", "car_head", "attention"}
    for name, shape in SHAPES.items():
        assert tuple(state[name].shape) == shape, name
    tiny = build_network("siamgat", load_variant("siamgat", "tiny").model).state_dict()
    assert list(tiny) == list(state)  # the tiny variant: same keys, narrower


def test_map_sizes_and_offset():
    net = _tiny()
    with torch.no_grad():
        assert net.backbone.features(torch.rand(1, 3, 127, 127) * 255).shape[-1] == 13
        assert net.backbone(torch.rand(1, 3, 287, 287) * 255).shape[-1] == 25
        assert net.backbone(torch.rand(1, 3, 255, 255) * 255).shape[-1] == 21
    p = load_variant("siamgat").params
    assert (p.score_size, p.derived_score_size, p.offset, p.instance_size) == (25, 25, 45, 287)
    # feature k of the cropped 287 map is centred on crop pixel 8 k + 45: an impulse there moves it
    x = torch.zeros(1, 3, 287, 287)
    x[..., 8 * 12 + 45, 8 * 12 + 45] = 255.0
    with torch.no_grad():
        d = (net.backbone(x) - net.backbone(torch.zeros_like(x))).abs().sum(1)[0]
    assert np.unravel_index(int(d.argmax()), d.shape) == (12, 12)


@pytest.mark.parametrize("rounding", ["truncate", "round"])
def test_template_mask_matches_loops(rounding):
    boxes = [(40.0, 45.3, 84.5, 77.0), (63 - 5.5, 63 - 40.2, 63 + 5.5, 63 + 40.2), (0.0, 0.0, 126.0, 126.0)]
    boxes += [(20.0, 24.0, 100.0, 104.0), (56.0, 55.99, 71.0, 72.0)]
    roi = torch.tensor(boxes, dtype=torch.float64)
    got = template_mask(roi, 13, rounding=rounding)
    for i, b in enumerate(boxes):
        np.testing.assert_array_equal(got[i, 0].numpy(), ref_mask(b, 13, rounding), err_msg=str(b))
    assert got[2, 0, 12].sum() == 0 and got[2, 0, :, 12].sum() == 0  # the official limit 12
    # the two official backbones differ exactly where a corner cell is .5 or more past an integer
    edge = torch.tensor([[60.0, 60.0, 64.0, 64.0]], dtype=torch.float64)  # cells 5.5 / 6.0
    a, b = template_mask(edge, 13, rounding="truncate"), template_mask(edge, 13, rounding="round")
    assert a.sum() == 1 and b.sum() == 0  # truncate: [5, 6); round half to even: [6, 6)


def test_attention_matches_loops():
    torch.manual_seed(0)
    att = GraphAttentionUnion(8, 8)
    randomise(att, 1)
    zf, xf = torch.randn(1, 8, 5, 5), torch.randn(1, 8, 7, 7)
    with torch.no_grad():
        torch.testing.assert_close(att(zf, xf), ref_attention(att, zf, xf), rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(att.fuse(att.template(zf), xf), att(zf, xf))


def test_template_roi_is_the_official_box():
    roi = template_roi(30.0, 24.0, 54.0, 127)
    scale = 127 / 54
    np.testing.assert_allclose(roi, [[63 - 15 * scale, 63 - 12 * scale, 63 + 15 * scale, 63 + 12 * scale]])
    assert roi.dtype == np.float64


class StubGAT(nn.Module):
    """Fixed-per-call maps of the right shapes (seeded by call count)."""

    def __init__(self, size=25, seed=0):
        super().__init__()
        self.size, self.seed, self.calls = size, seed, 0

    def template(self, z, roi):
        return z

    def track(self, x, state):
        g = torch.Generator().manual_seed(self.seed + self.calls)
        self.calls += 1
        s = self.size
        return {
            "cls": torch.randn(1, 2, s, s, generator=g),
            "loc": torch.exp(torch.randn(1, 4, s, s, generator=g) * 0.3) * 30,
            "cen": torch.randn(1, 1, s, s, generator=g),
        }


@pytest.mark.parametrize("preset", ["uav123", "otb100", "got10k", "lasot"])
def test_steps_equal_the_reference_on_fixed_maps(preset):
    p = load_variant("siamgat", "googlenet", preset).params
    tracker = SiamGATTracker(StubGAT(), p, official=True)
    frames, boxes = synthetic_sequence(6)
    tracker.init(frames[0], boxes[0])
    x, y, w, h = boxes[0]
    state = (x + (w - 1) / 2, y + (h - 1) / 2, w, h)
    ref_net = StubGAT()
    for f in frames[1:]:
        res = tracker.track(f)
        state = ref_step(state, ref_net.track(None, None), p, f.shape[:2])
        cx, cy, w, h = state
        np.testing.assert_allclose(res.box, (cx - w / 2, cy - h / 2, w, h), atol=1e-3)
        assert 0 <= res.score <= 1


@pytest.mark.parametrize("variant", ["tiny", "googlenet-round"])
def test_boxes_equal_the_loop_reference(variant):
    """Tiny network, random weights, crops that pad; the rounding backbone through the same tiny model."""
    net = _tiny()
    rounding = "round" if variant == "googlenet-round" else "truncate"
    if rounding == "round":
        net.backbone.rounding = "round"
    p = load_variant("siamgat", "tiny").params
    frames, boxes = synthetic_sequence(6)
    tracker = SiamGATTracker(net, p, official=True, precision="fp32")
    tracker.init(frames[0], boxes[0])
    ours = [tracker.track(f).box for f in frames[1:]]
    ref = ref_track_sequence(net, frames, boxes[0], p, rounding)
    np.testing.assert_allclose(np.array(ours), np.array(ref), atol=1e-3)


def test_default_mode_derives_the_score_size_and_fixes_the_half_pixel():
    p = load_variant("siamgat", overrides={"instance_size": 255}).params  # score_size left at 25
    assert SiamGATTracker(StubGAT(21), p).score_size == 21
    assert SiamGATTracker(StubGAT(21), p, official=True).score_size == 25
    official = SiamGATTracker(StubGAT(21), p, official=True)
    frames, boxes = synthetic_sequence(2)
    official.init(frames[0], boxes[0])
    with pytest.raises(ConfigError, match="score_size"):
        official.track(frames[1])
    p = load_variant("siamgat", "tiny").params
    a, b = SiamGATTracker(StubGAT(), p, official=True), SiamGATTracker(StubGAT(), p)
    assert a.scale_score == pytest.approx(193 / 24) and b.scale_score == 8.0
    for t in (a, b):
        t.init(frames[0], boxes[0])
        t.track(frames[1])
    # same state (this frame's coarse cell agrees), outputs differ by the half-pixel convention only
    if np.allclose(a.center, b.center):
        np.testing.assert_allclose(np.array(b.last_box())[:2] - np.array(a.last_box())[:2], 0.5, atol=1e-9)


def test_flat_centerness_does_not_give_nan():
    p = load_variant("siamgat", "tiny").params

    class Flat(StubGAT):
        def track(self, x, state):
            out = super().track(x, state)
            out["cen"] = torch.zeros_like(out["cen"])
            return out

    frames, boxes = synthetic_sequence(3)
    for official in (False, True):
        t = SiamGATTracker(Flat(), p, official=official)
        t.init(frames[0], boxes[0])
        res = t.track(frames[1])
        assert np.isfinite(res.box).all()
        if official:
            assert res.score == 0.0


@pytest.mark.parametrize("container", ["snapshot", "module", "no_counters"])
def test_official_containers_load_strictly(tmp_path, container):
    net = _tiny(1)
    state = net.state_dict()
    if container == "snapshot":
        torch.save({"epoch": 20, "state_dict": state, "optimizer": {}}, tmp_path / "m.pth")
    elif container == "module":
        torch.save({f"module.{k}": v for k, v in state.items()}, tmp_path / "m.pth")
    else:
        save_state_dict({k: v for k, v in state.items() if "num_batches" not in k}, tmp_path / "m.pth")
    t = build_tracker("siamgat", variant="tiny", weights=str(tmp_path / "m.pth"), precision="fp32")
    got = t.net.state_dict()
    for k, v in state.items():
        assert torch.equal(got[k], v) or ("num_batches" in k and container == "no_counters"), k
    fresh = build_network("siamgat", load_variant("siamgat", "tiny").model)
    bad = {k: v for k, v in state.items() if not k.startswith("attention.query")}
    save_state_dict(bad, tmp_path / "bad.pth")
    with pytest.raises(CheckpointMismatchError, match="attention.query"):
        load_weights(fresh, tmp_path / "bad.pth", TRACKERS.entry("siamgat"))


def test_weights_rows_name_their_variants():
    specs = {s.name: s for s in TRACKERS.entry("siamgat").weights}
    assert set(specs) == {
        "siamgat/googlenet-otb-uav",
        "siamgat/googlenet-got10k",
        "siamgat/googlenet-lasot",
        "siamgat/googlenet-trackingnet",
    }
    assert all(s.url.startswith("https://drive.google.com/") and not s.bundled for s in specs.values())
    assert "variant googlenet " in specs["siamgat/googlenet-otb-uav"].notes


def test_gat_targets():
    loc = gat_locations(25)
    assert loc[0, 0, 0] == 45 and loc[0, -1, 0] == 45 + 8 * 24 and loc[-1, 0, 1] == 237
    box = np.array([143 - 40, 143 - 20, 143 + 40, 143 + 20], np.float32)  # 80 x 40 at the centre
    label, ltrb, in_box = gat_target(loc, box, False)
    x, y = loc[..., 0], loc[..., 1]
    inside = lambda f: (  # noqa: E731
        (np.abs(x - 143) < 40 - f * 80) & (np.abs(y - 143) < 20 - f * 40)
    )
    np.testing.assert_array_equal(label == 1, inside(0.25))
    np.testing.assert_array_equal(label == -1, inside(0.1) & ~inside(0.25))
    np.testing.assert_array_equal(in_box, inside(0.0))
    assert (label == 1).sum() == 10 and ltrb.shape == (4, 25, 25)
    label, _, in_box = gat_target(loc, box, True)
    assert (label == 0).all() and not in_box.any()


def test_gat_losses_match_hand_computation():
    g = torch.Generator().manual_seed(0)
    cls, cen = torch.randn(1, 2, 3, 3, generator=g), torch.randn(1, 1, 3, 3, generator=g)
    loc = torch.rand(1, 4, 3, 3, generator=g) * 10 + 1
    ltrb = torch.rand(1, 4, 3, 3, generator=g) * 10 + 1
    label = torch.tensor([[[1, 0, -1], [0, 1, 0], [-1, 0, 0]]])
    in_box = torch.tensor([[[True, False, True], [False, True, False], [False, False, False]]])
    lc, ll, le = gat_losses(cls, loc, cen, label, ltrb, in_box)
    logp = torch.log_softmax(cls, 1)[0]
    pos = -(logp[1, 0, 0] + logp[1, 1, 1]) / 2
    neg = -(logp[0, 0, 1] + logp[0, 1, 0] + logp[0, 1, 2] + logp[0, 2, 1] + logp[0, 2, 2]) / 5
    assert float(lc) == pytest.approx(float(0.5 * pos + 0.5 * neg), rel=1e-6)
    idx = [(0, 0), (0, 2), (1, 1)]
    p = torch.stack([loc[0, :, i, j] for i, j in idx])
    t = torch.stack([ltrb[0, :, i, j] for i, j in idx])
    c = torch.sqrt(
        (torch.minimum(t[:, 0], t[:, 2]) / torch.maximum(t[:, 0], t[:, 2]))
        * (torch.minimum(t[:, 1], t[:, 3]) / torch.maximum(t[:, 1], t[:, 3]))
    )
    inter = (torch.minimum(p[:, 0], t[:, 0]) + torch.minimum(p[:, 2], t[:, 2])) * (
        torch.minimum(p[:, 1], t[:, 1]) + torch.minimum(p[:, 3], t[:, 3])
    )
    union = (p[:, 0] + p[:, 2]) * (p[:, 1] + p[:, 3]) + (t[:, 0] + t[:, 2]) * (t[:, 1] + t[:, 3]) - inter
    iou = -torch.log((inter + 1) / (union + 1))
    assert float(ll) == pytest.approx(float((iou * c).sum() / c.sum()), rel=1e-5)
    logits = torch.stack([cen[0, 0, i, j] for i, j in idx])
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, c)
    assert float(le) == pytest.approx(float(bce), rel=1e-6)
    # no positive: no regression, and the graph still backpropagates
    lc, ll, le = gat_losses(cls.requires_grad_(), loc, cen, torch.zeros_like(label), ltrb, in_box)
    assert float(ll.detach()) == 0 and float(le.detach()) == 0
    (lc + ll + le).backward()


def test_one_training_step_with_the_template_mask(tmp_path):
    from nighttrack.trackers.train import train

    from .test_train import _memory_sequence

    overrides = {"batch_size": 2, "pairs_per_epoch": 2, "epochs": 1, "warmup_epochs": 1, "neg": 0.5}
    final = train(
        [_memory_sequence(6, 0), _memory_sequence(6, 1)],
        tmp_path / "run",
        variant="tiny",
        preset="siamgat",
        family="siamgat",
        overrides=overrides,
        max_steps=1,
        checkpoint_every=1,
        log_every=1,
    )
    assert final.is_file()
    rows = (tmp_path / "run" / "log.csv").read_text().splitlines()
    assert len(rows) == 2 and "nan" not in rows[1]
    t = build_tracker("siamgat", variant="tiny", weights=str(final), precision="fp32")
    frames, boxes = synthetic_sequence(2)
    t.init(frames[0], boxes[0])
    assert np.isfinite(t.track(frames[1]).box).all()
