"""SiamBAN: BAN head, points, tracker maths vs a loop reference, presets, official keys, targets, losses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from nighttrack.trackers import TRACKERS, WEIGHTS, build_tracker, list_presets
from nighttrack.trackers.heads.ban import MultiBAN
from nighttrack.trackers.models import ModelConfig
from nighttrack.trackers.presets import Variant, load_variant
from nighttrack.trackers.siamban import BANParams, SiamBANModel, SiamBANTracker, grid_points
from nighttrack.trackers.targets_ban import ban_losses, ban_points, linear_iou_loss, point_target
from nighttrack.trackers.train import load_train_config

from nighttrack.crop import get_subwindow
from nighttrack.errors import ConfigError, MissingWeightsError
from nighttrack.types import TrackSequence
from nighttrack.weights import load_weights

from .helpers import synthetic_sequence
from .reference_siamban import RefSiamBAN, ref_head, ref_points

#: A three-level SiamBAN small enough for a test: MobileNetV2 x0.25 (layers 3, 5, 7), 16-channel neck.
TINY = ModelConfig(
    backbone="mobilenetv2",
    backbone_kwargs={"width_mult": 0.25, "used_layers": [3, 5, 7]},
    neck_in=(8, 24, 80),
    neck_out=(16, 16, 16),
    head="multiban",
    weighted=True,
)


def _sane(net: SiamBANModel, frames, box, seed: int = 0) -> SiamBANModel:
    """Non-trivial weights with usable outputs: BN statistics from a few crops, the loc heads' last conv
    damped and biased to ~40 px (exp() of an untrained network overflows), random fusion weights."""
    x, y, w, h = box
    c = (x + (w - 1) / 2, y + (h - 1) / 2)
    avg = np.array([60.0, 60.0, 60.0])
    z = np.stack([get_subwindow(f, c, 127, 70, avg) for f in frames[:2]])
    s = np.stack([get_subwindow(f, c, 255, 140, avg) for f in frames[:2]])
    t = lambda a: torch.from_numpy(a.transpose(0, 3, 1, 2).astype(np.float32))  # noqa: E731
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.momentum = None
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        net.train()
        net(t(z), t(s))
        net.eval()
        head = net.head
        for i in range(head.levels):
            level = head._level(i)
            level.loc.head[3].weight.mul_(0.05)
            level.loc.head[3].bias.fill_(math.log(40.0))
        n = head.levels
        head.cls_weight.copy_(torch.randn(n, generator=g))
        head.loc_weight.copy_(torch.randn(n, generator=g))
        head.loc_scale.copy_(1 + 0.1 * torch.randn(n, generator=g))
    return net


def _tiny_tracker(frames, box, official=True, **params):
    torch.manual_seed(0)
    net = _sane(SiamBANModel(TINY), frames, box)
    return SiamBANTracker(net, BANParams(**params), official=official, precision="fp32")


def test_multiban_keys_and_fusion_equal_the_written_out_forward():
    torch.manual_seed(0)
    head = MultiBAN([8, 8, 8], weighted=True).eval()
    keys = set(head.state_dict())
    assert {"cls_weight", "loc_weight", "loc_scale", "box2.cls.head.3.bias", "box4.loc.head.3.weight"} <= keys
    assert head.state_dict()["box3.cls.head.3.weight"].shape == (2, 8, 1, 1)
    assert head.state_dict()["box3.loc.head.3.weight"].shape == (4, 8, 1, 1)
    assert not any(k.startswith("rpn") for k in keys)
    assert "cls_weight" not in MultiBAN([8, 8], weighted=False).state_dict()
    with torch.no_grad():
        head.cls_weight.copy_(torch.tensor([0.3, -1.0, 2.0]))
        head.loc_weight.copy_(torch.tensor([1.0, 0.0, -0.5]))
        head.loc_scale.copy_(torch.tensor([0.2, 0.1, 0.3]))
        zs = [torch.randn(1, 8, 7, 7) for _ in range(3)]
        xs = [torch.randn(1, 8, 15, 15) for _ in range(3)]
        cls, loc = head(zs, xs)
        rc, rl = ref_head(head, zs, xs)
    assert cls.shape == (1, 2, 9, 9) and loc.shape == (1, 4, 9, 9) and bool((loc > 0).all())
    torch.testing.assert_close(cls, rc, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(loc, rl, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("size", [17, 25, 29])
def test_points_follow_the_official_grid(size):
    ours = grid_points(size, 8)
    np.testing.assert_array_equal(ours, np.asarray(ref_points(size), np.float32))
    assert ours[0].tolist() == [-(size // 2) * 8] * 2 and ours[1, 0] - ours[0, 0] == 8


@pytest.mark.parametrize("instance_size", [255, 287])
def test_boxes_equal_the_loop_reference(instance_size):
    frames, boxes = synthetic_sequence(6)  # starts near the border: the crops pad
    tracker = _tiny_tracker(frames, boxes[0], instance_size=instance_size)
    ref = RefSiamBAN(tracker.net, tracker.params)
    assert tracker.score_size == ref.S == (instance_size - 127) // 8 + 9
    tracker.init(frames[0], boxes[0])
    ref.init(frames[0], boxes[0])
    moved = 0.0
    for f in frames[1:]:
        ours = tracker.track(f)
        rbox, rscore = ref.track(f)
        np.testing.assert_allclose(ours.box, rbox, atol=1e-3)
        assert abs(ours.score - rscore) < 1e-5
        moved = max(moved, abs(ours.box[2] - boxes[0][2]))
    assert moved > 0.1  # the sizes really were updated (the check is not on a frozen box)


def test_default_mode_fixes_the_half_pixel_shift():
    frames, boxes = synthetic_sequence(3, start=(60, 40))  # no padding: both modes crop alike
    a = _tiny_tracker(frames, boxes[0], official=False)
    b = _tiny_tracker(frames, boxes[0], official=True)
    a.init(frames[0], boxes[0])
    b.init(frames[0], boxes[0])
    a._avg = b._avg  # the pad colour rounding is the other default fix
    for f in frames[1:]:
        ra, rb = a.track(f), b.track(f)
        np.testing.assert_allclose(np.subtract(ra.box, rb.box), [0.5, 0.5, 0, 0], atol=1e-9)


def test_untrained_network_never_gives_a_nan_box():
    frames, boxes = synthetic_sequence(3)
    torch.manual_seed(0)
    t = SiamBANTracker(SiamBANModel(TINY), BANParams(), precision="fp32")  # exp() overflows
    t.init(frames[0], boxes[0])
    for f in frames[1:]:
        res = t.track(f)
        assert np.isfinite(res.box).all() and np.isfinite(res.score)


def test_wrong_base_size_is_a_clear_error():
    frames, boxes = synthetic_sequence(2)
    t = _tiny_tracker(frames, boxes[0], base_size=0)
    t.init(frames[0], boxes[0])
    with pytest.raises(ConfigError, match="base_size"):
        t.track(frames[1])
    with pytest.raises(ConfigError, match="multiban"):
        SiamBANModel(ModelConfig(backbone="alexnetlegacy", head="rpn"))


def test_presets_hold_the_official_values():
    assert BANParams() == BANParams(penalty_k=0.14, window_influence=0.45, lr=0.30)  # config.py defaults
    assert BANParams().score_size == 25 and BANParams(instance_size=287).score_size == 29
    default = load_variant("siamban")
    assert (default.name, default.preset) == ("r50", "vot2018")
    p = default.params
    official = {  # (PENALTY_K, WINDOW_INFLUENCE, LR) of experiments/siamban_r50_l234{,_otb}/config.yaml
        "vot2018": (0.08513642556896711, 0.4632532824922313, 0.44418184746462425),
        "vot2019": (0.0012159181005195463, 0.334450048565355, 0.46386814967815493),
        "otb100": (0.020530504470126613, 0.3850733326567302, 0.4730770315643308),
    }
    assert (p.penalty_k, p.window_influence, p.lr) == official["vot2018"]
    for name, values in official.items():
        q = load_variant("siamban", "r50", name).params
        assert (q.penalty_k, q.window_influence, q.lr) == values
    for same in ("snot", "cgdenoiser"):
        assert load_variant("siamban", "r50", same).params == p
    names = {"vot2018", "vot2019", "otb100", "snot", "cgdenoiser", "search287"}
    assert names <= set(list_presets("siamban", "r50"))
    with pytest.raises(ConfigError, match="ratios"):
        load_variant("siamban", overrides={"ratios": (1.0,)})  # an anchor setting: not SiamBAN's
    assert TRACKERS.entry("siamban").official_order == "cgdenoiser-other"


def test_r50_official_keys_load_strictly_from_a_training_snapshot(tmp_path):
    net = SiamBANModel(load_variant("siamban").model)
    state = net.state_dict()
    # counts from the official ModelBuilder with siamban_r50_l234/config.yaml
    assert len(state) == 459 and sum(k.endswith("num_batches_tracked") for k in state) == 74
    assert sum(v.numel() for v in net.parameters()) == 53_932_123
    shapes = {
        "backbone.layer2.0.downsample.0.weight": (512, 256, 3, 3),
        "neck.downsample4.downsample.0.weight": (256, 2048, 1, 1),
        "head.box2.cls.conv_kernel.0.weight": (256, 256, 3, 3),
        "head.box3.cls.head.3.weight": (2, 256, 1, 1),
        "head.box4.loc.head.3.bias": (4,),
        "head.cls_weight": (3,),
        "head.loc_weight": (3,),
        "head.loc_scale": (3,),
    }
    assert {k: tuple(state[k].shape) for k in shapes} == shapes
    assert {k.split(".")[0] for k in state} == {"backbone", "neck", "head"}
    snapshot = {"module." + k: v for k, v in state.items() if not k.endswith("num_batches_tracked")}
    snapshot["module.head.loc_scale"] = torch.tensor([0.5, 0.25, 2.0])
    torch.save({"epoch": 20, "state_dict": snapshot}, tmp_path / "checkpoint_e20.pth")
    load_weights(net, tmp_path / "checkpoint_e20.pth", TRACKERS.entry("siamban"))  # strict, counters filled
    assert net.head.loc_scale.tolist() == [0.5, 0.25, 2.0]
    assert {"siamban/r50-l234", "siamban/r50-l234-otb"} <= set(WEIGHTS)
    with pytest.raises(MissingWeightsError, match="hqucv/siamban"):
        build_tracker("siamban", weights="siamban/r50-l234")


def test_training_points_and_a_hand_computed_target():
    pts = ban_points(25, 255, 8)
    assert pts[:, 0, 0].tolist() == [31, 31] and pts[:, 24, 24].tolist() == [223, 223]
    assert pts[:, 0, 1].tolist() == [39, 31]  # x runs along the columns
    cfg = load_train_config("siamban")
    rng = np.random.default_rng(0)
    pts = ban_points(5, 41, 8)  # x, y in {4, 12, 20, 28, 36}
    box = np.array([4.0, 12.0, 36.0, 28.0])  # 32 x 16 around (20, 20): inner semi-axes 8, 4; outer 16, 8
    label, ltrb = point_target(pts, box, False, cfg, rng)
    # offsets -16..16: positive (dx/8)^2 + (dy/4)^2 < 1 only at the centre; negative (dx/16)^2 + (dy/8)^2 > 1
    expected = np.array(
        [
            [0, 0, 0, 0, 0],
            [0, 0, -1, 0, 0],
            [-1, -1, 1, -1, -1],
            [0, 0, -1, 0, 0],
            [0, 0, 0, 0, 0],
        ]
    )
    np.testing.assert_array_equal(label, expected)
    assert ltrb[:, 2, 2].tolist() == [16, 8, 16, 8] and ltrb[:, 0, 0].tolist() == [0, -8, 32, 24]
    neg_label, neg_ltrb = point_target(pts, box, True, cfg, rng)  # only the inner ellipse, as negatives
    assert (neg_label == 0).sum() == 1 and neg_label[2, 2] == 0 and (neg_label == -1).sum() == 24
    assert not neg_ltrb.any()
    few = load_train_config("siamban", {"pos_num": 1, "total_num": 4})
    big = np.array([0.0, 0.0, 40.0, 40.0])  # inner semi-axes 10: 5 positives
    lab, _ = point_target(pts, big, False, few, rng)
    assert (lab == 1).sum() == 1 and (lab == 0).sum() == 3


def test_ban_losses_hand_computed():
    t = torch.tensor([[3.0, 3.0, 3.0, 3.0]])
    assert float(linear_iou_loss(t, t)) == pytest.approx(0.0, abs=1e-7)
    # pred 2 x 2 inside target 6 x 6, same point: I = 4, U = 36, loss 1 - 5 / 37
    assert float(linear_iou_loss(torch.ones(1, 4), t)) == pytest.approx(1 - 5 / 37, rel=1e-6)
    label = torch.tensor([[[1, 0], [-1, 0]]])
    cls = torch.zeros(1, 2, 2, 2)  # log-softmax log(1/2) everywhere
    delta = torch.full((1, 4, 2, 2), 3.0)
    lc, ll = ban_losses(cls, delta.clone(), label, delta)
    assert float(lc) == pytest.approx(math.log(2), rel=1e-6) and float(ll) == pytest.approx(0.0, abs=1e-6)
    cls[0, 1, 0, 0] = 2.0  # the positive's foreground logit: NLL log(1 + e^-2); negatives stay log 2
    lc, _ = ban_losses(cls, delta, label, delta)
    assert float(lc) == pytest.approx(0.5 * math.log(1 + math.exp(-2)) + 0.5 * math.log(2), rel=1e-6)
    no_pos = torch.tensor([[[0, 0], [-1, 0]]])
    lc, ll = ban_losses(cls.requires_grad_(), delta, no_pos, delta)
    assert float(ll.detach()) == 0.0 and lc.requires_grad


def test_training_runs_on_the_ban_head(tmp_path, monkeypatch):
    from nighttrack.trackers import train as train_mod

    frames, boxes = synthetic_sequence(6, size=(200, 150), start=(50, 40), step=(6, 3))
    paths = [Path(f"mem/{i}.png") for i in range(len(frames))]
    table = dict(zip(paths, frames))
    seq = TrackSequence("mem", paths, np.array(boxes), loader=table.__getitem__)
    tiny = Variant("siamban", "tiny", TINY, BANParams(), "vot2018")
    monkeypatch.setattr(train_mod, "load_variant", lambda family, variant: tiny)
    out = train_mod.train(
        [seq],
        tmp_path,
        variant="tiny",
        preset="siamban",
        overrides={"batch_size": 2, "epochs": 1, "warmup_epochs": 0, "pairs_per_epoch": 2},
        family="siamban",
        log_every=1,
    )
    assert out.is_file()
    log = (tmp_path / "log.csv").read_text().splitlines()
    assert len(log) == 2 and "nan" not in log[1]


def test_fast_network_fuses_the_ban_levels():
    from nighttrack.trackers.fast import FusedDepthwiseRPN, optimize_for_inference

    frames, boxes = synthetic_sequence(2)
    torch.manual_seed(0)
    net = _sane(SiamBANModel(TINY), frames, boxes[0])
    fast = optimize_for_inference(net)
    assert sum(isinstance(m, FusedDepthwiseRPN) for m in fast.modules()) == 3
    z, x = torch.rand(1, 3, 127, 127) * 255, torch.rand(1, 3, 255, 255) * 255
    with torch.no_grad():
        a = net.track(x, net.template(z))
        b = fast.track(x.contiguous(memory_format=torch.channels_last), fast.template(z))
    for k in a:
        torch.testing.assert_close(b[k], a[k], rtol=1e-4, atol=1e-4 * float(a[k].abs().max()))
