import csv

import pytest
import torch
from nighttrack.enhancers import build_enhancer
from nighttrack.enhancers.darkdata import darken, make_dark_set
from nighttrack.enhancers.train import load_train_config, train
from safetensors.torch import load_file

from nighttrack.cli import main
from nighttrack.errors import ConfigError, MissingDataError


@pytest.fixture(scope="module")
def dark_images(tmp_path_factory):
    import cv2
    import numpy as np

    root = tmp_path_factory.mktemp("dark")
    rng = np.random.default_rng(0)
    for i in range(3):
        img = (rng.random((40, 52, 3)) * 60).astype(np.uint8)
        cv2.imwrite(str(root / f"f{i}.png"), img)
    return root


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("model", ["dce", "darklighter"])
def test_resume_is_exact(dark_images, tmp_path, model):
    cfg = load_train_config("tiny" if model == "dce" else "tiny-darklighter")
    full = load_file(train(cfg, dark_images, tmp_path / "a"))
    assert train(cfg, dark_images, tmp_path / "b", max_steps=2).name == "checkpoint.pt"
    resumed = load_file(train(cfg, dark_images, tmp_path / "b"))
    assert full.keys() == resumed.keys()
    for k in full:
        assert torch.equal(full[k], resumed[k]), k
    steps = [int(r["step"]) for r in _rows(tmp_path / "b" / "log.csv")]
    assert steps == [1, 2, 3, 4]
    first = _rows(tmp_path / "a" / "log.csv")
    assert float(first[-1]["loss"]) != float(first[0]["loss"])


def test_training_reduces_exposure_loss_and_weights_load(dark_images, tmp_path):
    cfg = load_train_config("tiny", steps=30, lr=0.01, checkpoint_every=30)
    final = train(cfg, dark_images, tmp_path / "run")
    rows = _rows(tmp_path / "run" / "log.csv")
    assert float(rows[-1]["exp"]) < float(rows[0]["exp"])
    stage = build_enhancer("dce", weights=final, scale_factor=1)
    assert sorted(stage.net.state_dict()) == sorted(load_file(final))


def test_config_errors(dark_images, tmp_path):
    with pytest.raises(ConfigError, match="crop_size 64 is larger than image_size 48"):
        load_train_config("tiny", crop_size=64)
    with pytest.raises(ConfigError, match="unknown option"):
        load_train_config("tiny", lr_max=1.0)
    with pytest.raises(MissingDataError, match="no images"):
        train(load_train_config("tiny"), tmp_path, tmp_path / "x")


def test_cli_train_enhancer(dark_images, tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["train", "enhancer", "dce", "--images", str(dark_images), "--out", str(out), "--preset", "tiny"]
    assert main([*args, "--no-progress", "--steps", "3"]) == 0
    assert (out / "final.safetensors").is_file() and (out / "config.json").is_file()
    assert "wrote" in capsys.readouterr().out
    assert main([*args, "--preset", "dce-official", "--steps", "2", "--images", str(tmp_path / "none")]) == 2
    assert "training image folder not found" in capsys.readouterr().err


def test_darken_and_dark_set(tmp_path):
    import numpy as np

    day = np.full((16, 16, 3), 200, np.uint8)
    dark = darken(day, np.random.default_rng(0))
    assert dark.shape == day.shape and dark.dtype == np.uint8 and dark.mean() < 100
    out = make_dark_set(tmp_path, "val", crops_per_photo=1, size=32, seed=0)
    assert len(list((out / "dark").glob("*.png"))) == len(list((out / "day").glob("*.png"))) == 3


def test_dark_set_takes_the_night_simulator_from_the_caller(tmp_path):
    # the enhancers do not import SynthDark: the caller passes its simulate_night (here a stand-in)
    from types import SimpleNamespace

    from nighttrack.errors import InputContractError

    calls = []

    def night(day, light, rng):
        calls.append(light)
        return SimpleNamespace(noisy=day // 8)

    out = make_dark_set(tmp_path, "val", crops_per_photo=1, size=32, seed=0, simulator=night)
    assert len(calls) == 3 and len(list((out / "dark").glob("*.png"))) == 3
    with pytest.raises(InputContractError, match="simulator: expected 'simple' or a night simulator"):
        make_dark_set(tmp_path, "val", simulator="synthdark")


def test_extending_steps_resumes_but_other_changes_refuse(dark_images, tmp_path):
    from nighttrack.errors import InputContractError

    cfg = load_train_config("tiny")
    train(cfg, dark_images, tmp_path / "r", max_steps=2)
    longer = load_train_config("tiny", steps=6)
    assert train(longer, dark_images, tmp_path / "r").name == "final.safetensors"
    with pytest.raises(InputContractError, match="another configuration"):
        train(load_train_config("tiny", steps=8, lr=0.5), dark_images, tmp_path / "r")
