"""Training pairs: Restormer's crop layout, the split, determinism, and what each mode promises."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from nighttrack.synthdark.pairs import (
    brighten,
    generate_pairs,
    make_pair,
    pair_presets,
    read_pairs,
)

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError, UnknownNameError


@pytest.mark.parametrize("mode", ["sidd", "enhanced"])
def test_layout_split_and_manifest(tmp_path, mode):
    out = generate_pairs(tmp_path / "pairs", count=10, size=32, mode=mode, seed=1, val_fraction=0.2)
    train, val = read_pairs(out), read_pairs(out, "val")
    assert len(train) == 8 and len(val) == 2
    for noisy, clean in train + val:
        assert noisy.name == clean.name and noisy.parent.name == "input_crops"
        assert clean.parent.name == "target_crops"
        a, b = cv2.imread(str(noisy)), cv2.imread(str(clean))
        assert a.shape == b.shape == (32, 32, 3)
        assert not np.array_equal(a, b)
    manifest = json.loads((out / "pairs.json").read_text())
    assert manifest["mode"] == mode and len(manifest["pairs"]) == 10
    assert read_pairs(out / "train") == train


def test_same_seed_same_bytes_any_workers(tmp_path):
    a = generate_pairs(tmp_path / "a", count=6, size=32, seed=3)
    b = generate_pairs(tmp_path / "b", count=6, size=32, seed=3, workers=2)
    c = generate_pairs(tmp_path / "c", count=6, size=32, seed=4)
    files = sorted(p.relative_to(a) for p in a.rglob("*.png"))
    assert files == sorted(p.relative_to(b) for p in b.rglob("*.png"))
    assert all((a / f).read_bytes() == (b / f).read_bytes() for f in files)
    assert any((a / f).read_bytes() != (c / f).read_bytes() for f in files)


def test_enhanced_pairs_are_bright_and_noisier_than_sidd():
    cfg = pair_presets()["enhanced"]
    noise = {"sidd": [], "enhanced": []}
    for i in range(6):
        for mode in noise:
            noisy, clean, info = make_pair(i, 64, mode, seed=0)
            noise[mode].append(np.abs(noisy.astype(float) - clean).mean())
            if mode == "enhanced":
                lo, hi = cfg.target_mean_range
                assert lo - 0.08 < clean.mean() / 255 < hi + 0.08  # brightened to the drawn mean
                assert info["curve"] in cfg.curves
    assert np.median(noise["enhanced"]) > np.median(noise["sidd"])


@pytest.mark.parametrize("curve", ["gain", "gamma", "le-curve"])
def test_brighten_is_monotone_and_brightens(curve):
    x = np.linspace(0, 1, 50)[:, None, None] * np.ones((1, 1, 3))
    y = brighten(x, curve, 0.5 if curve == "le-curve" else 2.0)
    assert np.all(np.diff(y[:, 0, 0]) >= 0) and np.all(y >= x - 1e-9) and y.max() <= 1


def test_bad_arguments_and_broken_layouts(tmp_path):
    with pytest.raises(UnknownNameError, match="pair mode"):
        generate_pairs(tmp_path / "x", count=2, mode="raw")
    with pytest.raises(InputContractError, match="size"):
        generate_pairs(tmp_path / "x", count=2, size=15)
    out = generate_pairs(tmp_path / "p", count=3, size=16, val_fraction=0.0)
    with pytest.raises(InputContractError, match="exists"):
        generate_pairs(out, count=3, size=16)
    victim = read_pairs(out)[0][1]
    victim.unlink()
    with pytest.raises(DataFormatError, match=victim.name):
        read_pairs(out)
    with pytest.raises(MissingDataError, match="crop layout"):
        read_pairs(tmp_path / "nothing")


def test_scene_pairs_camera_target(tmp_path):
    noisy, clean, _ = make_pair(0, 48, "scene", seed=5)
    noisy_c, clean_c, _ = make_pair(0, 48, "scene", seed=5, clean_target="camera")
    assert np.array_equal(noisy, noisy_c)  # the same noisy side; only the target differs
    err = lambda a, b: np.abs(a.astype(np.float64) - b).mean()  # noqa: E731
    assert 0 < err(clean_c, noisy) < err(clean, noisy)
    out = generate_pairs(tmp_path / "p", count=2, size=32, mode="scene", seed=5, clean_target="camera")
    assert json.loads((out / "pairs.json").read_text())["clean_target"] == "camera"
    with pytest.raises(InputContractError, match="--mode scene"):
        make_pair(0, 32, "sidd", seed=0, clean_target="camera")
    with pytest.raises(UnknownNameError, match="clean target"):
        generate_pairs(tmp_path / "q", count=2, size=32, mode="scene", clean_target="day")
