"""One vocabulary for the three trainers: the same flags and preset names for the same thing, the old
names refused (flags, one line naming the new one) or translated (preset keys, checkpoints)."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import logging

import cv2
import pytest
import torch

from nighttrack.cli import main
from nighttrack.commands import train as train_command
from nighttrack.commands.train_options import OPTIONAL, RENAMED_FLAGS, SHARED
from nighttrack.errors import ConfigError
from nighttrack.training import (
    RENAMED_HYPERPARAMETERS,
    CSVLog,
    checkpoint_path,
    read_training_state,
    rename_hyperparameters,
    stop_step,
)
from tests.denoisers.test_train import make_pairs
from tests.trackers.helpers import synthetic_sequence
from tests.trackers.test_train import TINY

FAMILIES = tuple(train_command.FAMILIES)
#: The optional shared flags each trainer has (the others have no such concept; docs/usage.md says why).
HAS = {
    "enhancer": {"steps", "batch_size", "lr"},
    "denoiser": {"steps", "lr", "precision"},
    "tracker": {"batch_size", "lr", "precision"},
}


def _parsers() -> dict[str, argparse.ArgumentParser]:
    root = argparse.ArgumentParser()
    train_command.add_arguments(root)
    sub = next(a for a in root._actions if isinstance(a, argparse._SubParsersAction))
    return {family: sub.choices[family] for family in FAMILIES}


def _flags(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {s: a for a in parser._actions for s in a.option_strings}


@pytest.mark.parametrize("family", FAMILIES)
def test_every_trainer_takes_the_shared_flags_under_one_name(family):
    parsers = _parsers()
    flags = _flags(parsers[family])
    reference = _flags(parsers["enhancer"])
    for dest in (*SHARED, *HAS[family]):
        flag = "--" + dest.replace("_", "-")
        assert flag in flags, f"train {family}: no {flag}"
        action, ref = flags[flag], reference.get(flag) or _flags(parsers["denoiser"])[flag]
        assert (action.dest, action.type, type(action)) == (ref.dest, ref.type, type(ref)), flag
    for dest in set(OPTIONAL) - HAS[family]:
        assert "--" + dest.replace("_", "-") not in flags  # a flag a trainer would ignore is not offered
    assert "--no-resume" in flags and "--no-progress" in flags and "--preset" in flags


@pytest.mark.parametrize("family", FAMILIES)
def test_old_flags_are_refused_with_one_line_naming_the_new_one(family, capsys):
    old = {"enhancer": {}, "denoiser": RENAMED_FLAGS, "tracker": {"--config": "--preset"}}[family]
    name = {"enhancer": "dce", "denoiser": "cgd", "tracker": "siamrpnpp"}[family]
    for flag, new in old.items():
        with pytest.raises(SystemExit) as exit_:
            main(["train", family, name, "--out", "o", "--data", "d", "--images", "i", flag, "3"])
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and err.strip() == f"nighttrack: error: {flag} is now {new}"
    help_text = _parsers()[family].format_help()
    assert "--iters" not in help_text and "--ckpt-every" not in help_text


def test_the_preset_dataclasses_use_the_shared_names():
    from nighttrack.enhancers.train import TrainConfig

    from nighttrack.denoisers.train import TrainPreset

    for cls in (TrainPreset, TrainConfig):
        names = {f.name for f in dataclasses.fields(cls)}
        assert {"steps", "lr", "seed", "checkpoint_every", "log_every"} <= names
        assert not names & set(RENAMED_HYPERPARAMETERS)


def test_an_old_preset_key_or_override_loads_under_the_new_name(monkeypatch, caplog):
    from nighttrack.denoisers import train as dtrain

    smoke = {k: v for k, v in dtrain._train_presets()["smoke"].items()}
    old = {
        ("iters" if k == "steps" else "ckpt_every" if k == "checkpoint_every" else k): v
        for k, v in smoke.items()
    }
    monkeypatch.setattr(dtrain, "_train_presets", lambda: {"old": old, "smoke": smoke})
    with caplog.at_level(logging.WARNING):
        hp = dtrain.get_train_preset("old")
    assert (hp.steps, hp.checkpoint_every) == (smoke["steps"], smoke["checkpoint_every"])
    assert "'iters' is now called 'steps'" in caplog.text
    assert dtrain.get_train_preset("smoke", iters=7, ckpt_every=3).steps == 7
    with pytest.raises(ConfigError, match="'iters' is the old name of 'steps'; give only 'steps'"):
        dtrain.get_train_preset("smoke", iters=7, steps=8)
    with pytest.raises(ConfigError, match="'ckpt_every' is the old name"):
        rename_hyperparameters({"ckpt_every": 1, "checkpoint_every": 2}, "x")


def test_a_denoiser_run_checkpointed_under_the_old_names_resumes_exactly(tmp_path):
    from nighttrack.denoisers.train import train

    root = make_pairs(tmp_path / "p")
    kw = dict(preset="smoke", config="tiny", progress=False, val_every=0)
    train("cgd", root, tmp_path / "a", **kw)
    train("cgd", root, tmp_path / "b", max_steps=2, **kw)
    ckpt = checkpoint_path(tmp_path / "b")
    state = torch.load(ckpt, weights_only=True)
    hp = state["config"]["train"]
    hp["iters"], hp["ckpt_every"] = hp.pop("steps"), hp.pop("checkpoint_every")  # as the old trainer wrote
    buf = io.BytesIO()
    torch.save(state, buf)
    ckpt.write_bytes(buf.getvalue())
    read = read_training_state(ckpt)["config"]["train"]
    assert read["steps"] == 4 and "iters" not in read and read["checkpoint_every"] == 1
    assert train("cgd", root, tmp_path / "b", **kw)["steps"] == 4
    a, b = (torch.load(checkpoint_path(tmp_path / r), weights_only=True)["model"] for r in "ab")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_log_with_an_old_column_keeps_its_values_on_resume(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("step,loss,sec_per_iter\n1,0.5,0.25\n2,0.4,0.5\n")
    log = CSVLog(path, ["step", "loss", "sec_per_step"], resume_step=1)
    log.write(step=2, loss=0.3, sec_per_step=0.75)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["step"], r["sec_per_step"]) for r in rows] == [("1", "0.25"), ("2", "0.75")]


def test_max_steps_counts_the_steps_of_this_call():
    assert stop_step(0, 10) == 10 and stop_step(4, 10, 3) == 7 and stop_step(8, 10, 5) == 10
    with pytest.raises(ConfigError, match="max_steps"):
        stop_step(0, 10, 0)


def _data(family, tmp_path, skip=()):
    """Arguments of a tiny run of ``family`` (the tracker's TINY overrides but those in ``skip``)."""
    if family == "enhancer":
        import numpy as np

        root = tmp_path / "dark"
        root.mkdir()
        rng = np.random.default_rng(0)
        for i in range(3):
            cv2.imwrite(str(root / f"f{i}.png"), (rng.random((40, 52, 3)) * 60).astype(np.uint8))
        return ["dce", "--images", str(root), "--preset", "tiny"]
    if family == "denoiser":
        return ["cgd", "--data", str(make_pairs(tmp_path / "p")), "--preset", "smoke", "--config", "tiny"]
    root = tmp_path / "got10k" / "train"
    frames, boxes = synthetic_sequence(4, size=(200, 150), start=(50, 40))
    for name in ("GOT-10k_Train_000001", "GOT-10k_Train_000002"):
        (root / name).mkdir(parents=True)
        for i, f in enumerate(frames):
            cv2.imwrite(str(root / name / f"{i + 1:08d}.jpg"), f)
        (root / name / "groundtruth.txt").write_text("\n".join(",".join(map(str, b)) for b in boxes) + "\n")
    return ["siamrpnpp", "--data", str(root), *[f"--set={k}={v}" for k, v in TINY.items() if k not in skip]]


@pytest.mark.parametrize("family", FAMILIES)
def test_the_shared_flags_reach_every_trainer(family, tmp_path):
    out = tmp_path / "run"
    shared = [
        "--out",
        str(out),
        "--seed",
        "3",
        "--checkpoint-every",
        "1",
        "--log-every",
        "1",
        "--no-progress",
    ]
    argv = ["-q", "train", family, *_data(family, tmp_path), *shared]
    assert main([*argv, "--max-steps", "1"]) == 0
    state = read_training_state(checkpoint_path(out))
    assert state["step"] == 1
    assert main([*argv, "--max-steps", "2"]) == 0  # resumed: two more steps
    assert read_training_state(checkpoint_path(out))["step"] == 3
    assert main([*argv, "--max-steps", "1", "--no-resume"]) == 0  # started again
    assert read_training_state(checkpoint_path(out))["step"] == 1
    with open(out / "log.csv", newline="") as f:
        assert [r["step"] for r in csv.DictReader(f)] == ["1"]
    config = state["config"]
    seed = {"enhancer": config.get("seed"), "tracker": config.get("seed")}.get(family)
    if family == "denoiser":
        seed = json.loads((out / "train.json").read_text())["preset"]["seed"]
    assert seed == 3


def test_the_bundled_denoisers_recorded_recipes_are_still_their_presets():
    """Each bundled CGD's train.json recorded its preset under the old names (``iters``, ``ckpt_every``):
    read back as overrides, they give today's preset of that name, so the recorded command reproduces."""
    from importlib import resources

    from nighttrack.denoisers.train import get_train_preset

    folder = resources.files("nighttrack.denoisers").joinpath("weights")
    records = [f for f in folder.iterdir() if f.name.endswith("_train.json")]
    assert records
    for record in records:
        preset = json.loads(record.read_text())["preset"]
        assert "iters" in preset  # written before the rename
        name = preset.pop("name")
        assert get_train_preset(name, **preset) == get_train_preset(name), record.name


#: Where each trainer's checkpoint records the value of --steps, --batch-size and --lr (None: no flag).
RECORDED = {
    "enhancer": {"steps": ("steps",), "batch_size": ("batch_size",), "lr": ("lr",)},
    "denoiser": {"steps": ("train", "steps"), "batch_size": None, "lr": ("train", "lr")},
    "tracker": {"steps": None, "batch_size": ("train", "batch_size"), "lr": ("train", "base_lr")},
}


@pytest.mark.parametrize("family", FAMILIES)
def test_steps_batch_size_and_lr_reach_the_run_configuration(family, tmp_path, capsys):
    out = tmp_path / "run"
    values = {"steps": "3", "batch_size": "2", "lr": "0.0031"}
    flags = [
        f
        for dest, at in RECORDED[family].items()
        if at
        for f in ("--" + dest.replace("_", "-"), values[dest])
    ]
    argv = ["-q", "train", family, *_data(family, tmp_path, skip=("batch_size",)), "--out", str(out)]
    argv += ["--max-steps", "1", *flags]
    assert main(argv) == 0
    config = read_training_state(checkpoint_path(out))["config"]
    for dest, at in RECORDED[family].items():
        if at is not None:
            value = config
            for key in at:
                value = value[key]
            assert value == pytest.approx(float(values[dest])), dest
    if family == "tracker":  # one value, given twice: refused
        assert main([*argv, "--set", "batch_size=4", "--no-resume"]) == 2
        assert "--batch-size and --set batch_size=... both given" in capsys.readouterr().err
