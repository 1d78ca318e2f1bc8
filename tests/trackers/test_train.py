"""Training: anchor targets and losses (trackers.md §6.3), pair sampling, schedule, exact resume, CLI."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from nighttrack.trackers.targets import anchor_target, rpn_losses, training_anchors
from nighttrack.trackers.train import load_train_config, lr_at_epoch, train
from nighttrack.trackers.train_data import PairSampler, read_got10k_train

from nighttrack.commands.train_tracker import load_training_sequences
from nighttrack.errors import ConfigError, MissingDataError
from nighttrack.types import TrackSequence
from nighttrack.weights import load_state_dict_file

from .helpers import synthetic_sequence

TINY = {"batch_size": 2, "pairs_per_epoch": 4, "epochs": 3, "warmup_epochs": 1}


def _memory_sequence(n=8, seed=0):
    frames, boxes = synthetic_sequence(n, size=(200, 150), start=(50, 40), step=(6, 3), seed=seed)
    paths = [Path(f"mem{seed}/{i}.png") for i in range(n)]
    table = dict(zip(paths, frames))
    return TrackSequence(f"mem{seed}", paths, np.array(boxes), loader=table.__getitem__)


def test_training_anchors_grid():
    a = training_anchors(17, 255, 8, (0.33, 0.5, 1, 2, 3), (8,))
    assert a.shape == (4, 5, 17, 17)
    assert a[0, 0, 0, 0] == 127 - 8 * 8 and a[0, 0, 0, -1] == 127 + 8 * 8 and a[1, 0, -1, 0] == 127 + 64
    assert a[2, 2, 3, 3] == 64 and a[3, 0, 0, 0] == 32


def test_anchor_target_positive_and_negative_pairs():
    cfg = load_train_config("siamrpnpp-cpu")
    a = training_anchors(17, 255, 8, (0.33, 0.5, 1, 2, 3), (8,))
    rng = np.random.default_rng(0)
    box = np.array([127 - 32, 127 - 32, 127 + 32, 127 + 32], np.float32)  # the 64 x 64 anchor at the centre
    cls, delta, weight = anchor_target(a, box, False, cfg, rng)
    assert cls[2, 8, 8] == 1 and 0 < (cls == 1).sum() <= 16 and (cls == 0).sum() == 48
    np.testing.assert_allclose(delta[:, 2, 8, 8], 0, atol=1e-6)
    assert weight.sum() == pytest.approx(1.0, abs=1e-4)
    cls, delta, weight = anchor_target(a, box, True, cfg, rng)
    assert (cls == 1).sum() == 0 and (cls == 0).sum() == 16 and weight.sum() == 0
    rows = np.where(cls == 0)[1]
    assert rows.min() >= 8 - 3 and rows.max() <= 8 + 4


def test_rpn_losses_match_hand_computation():
    g = torch.Generator().manual_seed(0)
    cls, loc = torch.randn(1, 10, 3, 3, generator=g), torch.randn(1, 20, 3, 3, generator=g)
    label = -torch.ones(1, 5, 3, 3, dtype=torch.long)
    label[0, 1, 1, 1], label[0, 0, 0, 0], label[0, 4, 2, 2] = 1, 0, 0
    delta = torch.randn(1, 4, 5, 3, 3, generator=g)
    weight = torch.zeros(1, 5, 3, 3)
    weight[0, 1, 1, 1] = 1.0
    lc, ll = rpn_losses(cls, loc, label, delta, weight)
    logp = torch.log_softmax(cls.view(1, 2, 5, 3, 3), dim=1)
    pos = -logp[0, 1, 1, 1, 1]
    neg = -(logp[0, 0, 0, 0, 0] + logp[0, 0, 4, 2, 2]) / 2
    assert float(lc) == pytest.approx(float(0.5 * pos + 0.5 * neg), rel=1e-6)
    expected = (loc.view(1, 4, 5, 3, 3)[0, :, 1, 1, 1] - delta[0, :, 1, 1, 1]).abs().sum()
    assert float(ll) == pytest.approx(float(expected), rel=1e-6)


def test_schedule_warms_up_then_decays():
    cfg = load_train_config("siamrpnpp")
    lrs = [lr_at_epoch(cfg, e) for e in range(cfg.epochs)]
    assert (
        lrs[0] == pytest.approx(0.005) and lrs[5] == pytest.approx(0.01) and lrs[-1] == pytest.approx(0.0005)
    )
    assert all(a < b for a, b in zip(lrs[:5], lrs[1:6])) and all(a > b for a, b in zip(lrs[5:], lrs[6:]))


def test_pairs_put_the_target_where_the_box_says():
    cfg = load_train_config("siamrpnpp-cpu", {"search_color": 0, "template_color": 0, "search_blur": 0})
    sampler = PairSampler([_memory_sequence()], cfg, np.zeros((3, 3)), seed=0)
    for _ in range(4):
        p = sampler.sample()
        assert p.template.shape == (3, 127, 127) and p.search.shape == (3, 255, 255)
        if not p.negative:
            x1, y1, x2, y2 = p.box
            side = np.sqrt((x2 - x1 + (x2 - x1 + y2 - y1) / 2) * (y2 - y1 + (x2 - x1 + y2 - y1) / 2))
            assert 127 * 0.8 < side < 127 * 1.2  # context square ~ 127 px (scale jitter 18 %)
            inside = p.search[:, int(y1) + 3 : int(y2) - 3, int(x1) + 3 : int(x2) - 3]
            assert inside.mean() > 110  # the bright target, not the dark background


def test_resume_is_exact(tmp_path):
    seqs = [_memory_sequence(seed=0), _memory_sequence(seed=1)]
    train(seqs, tmp_path / "a", overrides=TINY, max_steps=4, checkpoint_every=2, log_every=1)
    train(seqs, tmp_path / "b", overrides=TINY, max_steps=2, checkpoint_every=2, log_every=1)
    train(seqs, tmp_path / "b", overrides=TINY, max_steps=2, checkpoint_every=2, log_every=1)  # 2 more
    a = torch.load(tmp_path / "a" / "checkpoint.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "b" / "checkpoint.pt", weights_only=True)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    rows = (tmp_path / "b" / "log.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3", "4"]
    rows_a = (tmp_path / "a" / "log.csv").read_text().splitlines()
    assert [r.rsplit(",", 1)[0] for r in rows[1:]] == [r.rsplit(",", 1)[0] for r in rows_a[1:]]  # same losses


def test_training_finishes_with_official_key_weights(tmp_path):
    final = train([_memory_sequence()], tmp_path / "run", overrides=TINY, log_every=1, precision="bf16")
    state = load_state_dict_file(final)
    assert (
        "backbone.features.0.weight" in state and state["rpn_head.cls.head.3.weight"].dtype == torch.float16
    )
    from nighttrack.trackers import build_tracker

    t = build_tracker("siamrpnpp", variant="alex-narrow", weights=final)
    frames, boxes = synthetic_sequence(2)
    t.init(frames[0], boxes[0])
    assert np.isfinite(t.track(frames[1]).box).all()


def test_size_mismatch_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="size not match"):
        train([_memory_sequence()], tmp_path, overrides={**TINY, "output_size": 25})


def test_got10k_layout_and_cli(tmp_path):
    root = tmp_path / "got10k" / "train"
    frames, boxes = synthetic_sequence(4, size=(200, 150), start=(50, 40))
    for name in ("GOT-10k_Train_000001", "GOT-10k_Train_000002"):
        d = root / name
        d.mkdir(parents=True)
        for i, f in enumerate(frames):
            cv2.imwrite(str(d / f"{i + 1:08d}.jpg"), f)
        (d / "groundtruth.txt").write_text("\n".join(",".join(f"{v:.1f}" for v in b) for b in boxes) + "\n")
    seqs = read_got10k_train(root)
    assert [s.name for s in seqs] == ["GOT-10k_Train_000001", "GOT-10k_Train_000002"] and len(seqs[0]) == 4
    assert len(load_training_sequences([root])) == 2
    from nighttrack.cli import main

    sets = [f"--set={k}={v}" for k, v in TINY.items()]
    rc = main(
        [
            "-q",
            "train",
            "tracker",
            "siamrpnpp",
            "--data",
            str(root),
            "--out",
            str(tmp_path / "o"),
            "--max-steps",
            "1",
            *sets,
        ]
    )
    assert rc == 0 and (tmp_path / "o" / "checkpoint.pt").is_file()
    with pytest.raises(MissingDataError):
        read_got10k_train(tmp_path / "nothing")


def test_car_targets_and_losses():
    from nighttrack.trackers.targets_car import car_locations, car_losses, car_target, iou_loss

    loc = car_locations(25, 255, 8)
    assert loc[0, 0].tolist() == [32, 32] and loc[24, 24].tolist() == [224, 224]
    box = np.array([100, 110, 160, 140], np.float32)  # 60 x 30, centre (130, 125)
    label, ltrb = car_target(loc, box, False)
    xs, ys = loc[..., 0][label == 1], loc[..., 1][label == 1]
    assert (
        label.sum() > 0 and xs.min() > 100 + 18 and xs.max() < 160 - 18 and ys.min() > 119 and ys.max() < 131
    )
    assert car_target(loc, box, True)[0].sum() == 0
    t = torch.tensor([[10.0, 5.0, 10.0, 5.0]])
    assert float(iou_loss(t, t)) == pytest.approx(0.0, abs=1e-6)
    assert float(iou_loss(t * 2, t)) == pytest.approx(-np.log((200 + 1) / (800 + 1)), rel=1e-5)
    g = torch.Generator().manual_seed(0)
    cls, cen = torch.randn(1, 2, 25, 25, generator=g), torch.randn(1, 1, 25, 25, generator=g)
    pred = torch.from_numpy(ltrb)[None].clone()
    lc, ll, le = car_losses(cls, pred, cen, torch.from_numpy(label)[None], torch.from_numpy(ltrb)[None])
    assert float(ll) == pytest.approx(0.0, abs=1e-5) and float(le) > 0 and float(lc) > 0


def test_tracker_loss_is_frozen_seeded_by_step_and_reaches_the_stage():
    """trackers.tracker_loss: pysot's loss of a frozen tracker; the gradient reaches only the stage."""
    from nighttrack.trackers import tracker_loss

    seqs = [_memory_sequence(8, seed=s) for s in range(2)]
    loss = tracker_loss(seqs, "siamrpnpp", variant="alex-narrow", weights="random", batch=2, seed=3)
    assert loss.cfg.search_color == 0 and loss.cfg.search_blur == 0 and loss.cfg.search_shift > 0
    z1, x1, t1 = loss.pairs(5)
    z2, x2, t2 = loss.pairs(5)
    assert torch.equal(z1, z2) and torch.equal(x1, x2) and all(torch.equal(a, b) for a, b in zip(t1, t2))
    assert not torch.equal(loss.pairs(6)[1], x1)
    assert z1.shape == (2, 3, 127, 127) and x1.shape == (2, 3, 255, 255)
    gain = torch.ones((), requires_grad=True)
    total, cls, loc = loss(lambda bgr: bgr * gain, 5)
    parts = float(cls.detach()) + loss.cfg.loc_weight * float(loc.detach())
    assert float(total.detach()) == pytest.approx(parts)
    total.backward()
    assert gain.grad is not None and float(gain.grad.abs()) > 0
    assert all(p.grad is None for p in loss.net.parameters())
    with torch.no_grad():
        again, _, _ = loss(lambda bgr: bgr, 5)
    assert float(again) == pytest.approx(float(total.detach()), rel=1e-5)  # same step, same pairs and labels
    with pytest.raises(ConfigError, match="anchor head"):
        tracker_loss(seqs, "siamcar", weights="random")
