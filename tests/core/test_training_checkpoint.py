"""One checkpoint layout for the three trainers: same file, same keys, earlier layouts still resume."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import torch

from nighttrack.errors import CheckpointError
from nighttrack.training import (
    CHECKPOINT_KEYS,
    checkpoint_path,
    find_checkpoint,
    load_training_state,
    read_training_state,
    save_training_state,
)


def _legacy(state: dict, extra: dict) -> dict:
    """What the trainers wrote before the shared layout: no format, the rest in ``extra``."""
    return {k: state[k] for k in ("step", "model", "optimizer", "scheduler", "rng")} | {"extra": extra}


def _write_legacy(run: Path, name: str, translate) -> None:
    """Rewrite ``run``'s checkpoint in the earlier layout at ``run/name`` (and remove the new one)."""
    state = torch.load(checkpoint_path(run), weights_only=True)
    buf = io.BytesIO()
    torch.save(_legacy(state, translate(state)), buf)
    (run / name).parent.mkdir(parents=True, exist_ok=True)
    (run / name).write_bytes(buf.getvalue())
    checkpoint_path(run).unlink()


def _same_model(a: Path, b: Path) -> bool:
    sa, sb = (torch.load(p, weights_only=True)["model"] for p in (a, b))
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_round_trip_keeps_every_key(tmp_path):
    net = torch.nn.Linear(3, 2)
    opt = torch.optim.SGD(net.parameters(), lr=0.1, momentum=0.9)
    sched = torch.optim.lr_scheduler.StepLR(opt, 2)
    net(torch.ones(1, 3)).sum().backward()
    opt.step(), sched.step()
    gen = np.random.default_rng(4)
    path = save_training_state(
        tmp_path / "c.pt", 3, net, opt, sched, config={"lr": 0.1}, data_rng=gen.bit_generator.state
    )
    raw = torch.load(path, weights_only=True)
    assert tuple(raw) == CHECKPOINT_KEYS and raw["format"] == 2
    net2 = torch.nn.Linear(3, 2)
    opt2 = torch.optim.SGD(net2.parameters(), lr=0.1, momentum=0.9)
    sched2 = torch.optim.lr_scheduler.StepLR(opt2, 2)
    info = load_training_state(path, net2, opt2, sched2)
    assert info["step"] == 3 and info["config"] == {"lr": 0.1}
    assert info["data_rng"] == gen.bit_generator.state
    assert torch.equal(net.weight, net2.weight) and sched2.last_epoch == sched.last_epoch
    assert opt2.state_dict()["state"][0]["momentum_buffer"].shape == (2, 3)


def test_find_checkpoint_prefers_the_current_layout(tmp_path):
    assert find_checkpoint(tmp_path) is None
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "last.pt").write_bytes(b"")
    assert find_checkpoint(tmp_path) == tmp_path / "checkpoints" / "last.pt"
    (tmp_path / "last.pt").write_bytes(b"")
    assert find_checkpoint(tmp_path) == tmp_path / "last.pt"
    checkpoint_path(tmp_path).write_bytes(b"")
    assert find_checkpoint(tmp_path) == tmp_path / "checkpoint.pt"


def test_bad_and_newer_checkpoints_are_one_line_errors(tmp_path):
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="junk.pt: not a readable training checkpoint"):
        read_training_state(tmp_path / "junk.pt")
    torch.save({"format": 99, "step": 1, "model": {}}, tmp_path / "new.pt")
    with pytest.raises(CheckpointError, match="format 99 is newer"):
        read_training_state(tmp_path / "new.pt")


def test_enhancer_trainer_writes_the_layout_and_resumes_its_old_one(tmp_path):
    import cv2
    from nighttrack.enhancers.train import load_train_config, train

    images = tmp_path / "images"
    images.mkdir()
    rng = np.random.default_rng(0)
    for i in range(3):
        cv2.imwrite(str(images / f"f{i}.png"), (rng.random((40, 52, 3)) * 60).astype(np.uint8))
    cfg = load_train_config("tiny")
    full = train(cfg, images, tmp_path / "a")
    assert train(cfg, images, tmp_path / "b", max_steps=2) == checkpoint_path(tmp_path / "b")
    state = read_training_state(checkpoint_path(tmp_path / "b"))
    assert state["step"] == 2 and state["config"]["model"] == "dce" and state["data_rng"] is not None
    _write_legacy(tmp_path / "b", "last.pt", lambda s: {"data_rng": s["data_rng"], "config": s["config"]})
    resumed = train(cfg, images, tmp_path / "b")
    from safetensors.torch import load_file

    a, b = load_file(full), load_file(resumed)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_denoiser_trainer_writes_the_layout_and_resumes_its_old_one(tmp_path):
    from nighttrack.denoisers.train import train
    from tests.denoisers.test_train import make_pairs

    root = make_pairs(tmp_path / "p")
    kw = dict(preset="smoke", config="tiny", progress=False, val_every=0)
    train("cgd", root, tmp_path / "a", **kw)
    train("cgd", root, tmp_path / "b", max_steps=2, **kw)
    state = read_training_state(checkpoint_path(tmp_path / "b"))
    assert state["step"] == 2 and state["config"]["preset"] == "smoke" and state["config"]["model"] == "cgd"
    _write_legacy(tmp_path / "b", "checkpoints/last.pt", lambda s: {"preset": "smoke", "model": "cgd"})
    assert read_training_state(tmp_path / "b" / "checkpoints" / "last.pt")["config"] == {
        "preset": "smoke",
        "model": "cgd",
    }
    result = train("cgd", root, tmp_path / "b", **kw)
    assert Path(result["checkpoint"]) == checkpoint_path(tmp_path / "b")
    assert _same_model(checkpoint_path(tmp_path / "a"), checkpoint_path(tmp_path / "b"))


def test_tracker_trainer_writes_the_layout_and_resumes_its_old_one(tmp_path):
    from nighttrack.trackers.train import train

    from tests.trackers.test_train import TINY, _memory_sequence

    seqs = [_memory_sequence(seed=0), _memory_sequence(seed=1)]
    kw = dict(overrides=TINY, checkpoint_every=2, log_every=1)
    train(seqs, tmp_path / "a", max_steps=4, **kw)
    train(seqs, tmp_path / "b", max_steps=2, **kw)
    state = read_training_state(checkpoint_path(tmp_path / "b"))
    assert state["step"] == 2 and state["config"]["variant"] == "alex-narrow" and len(state["data_rng"]) == 1
    _write_legacy(tmp_path / "b", "checkpoint.pt.old", lambda s: {"sampler": s["data_rng"]})
    (tmp_path / "b" / "checkpoint.pt.old").rename(checkpoint_path(tmp_path / "b"))  # same name, old keys
    assert "format" not in torch.load(checkpoint_path(tmp_path / "b"), weights_only=True)
    train(seqs, tmp_path / "b", max_steps=2, **kw)  # two more steps: to step 4
    assert _same_model(checkpoint_path(tmp_path / "a"), checkpoint_path(tmp_path / "b"))
