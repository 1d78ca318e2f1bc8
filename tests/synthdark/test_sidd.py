"""SIDD readers on tiny local fixtures written by the tests (no real SIDD needed)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nighttrack.synthdark.sidd import read_pairs, read_sidd_blocks, read_sidd_medium

from nighttrack.errors import DataFormatError, MissingDataError


def _png(path, value):
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.full((8, 8, 3), value, np.uint8))


def test_sidd_medium_pairs_scene_folders(tmp_path):
    scenes = ["0001_001_S6_00100_00060_3200_L", "0002_001_S6_00100_00020_3200_N"]
    for i, s in enumerate(scenes):
        for k in ("010", "011"):
            _png(tmp_path / "Data" / s / f"GT_SRGB_{k}.PNG", 10 * i)
            _png(tmp_path / "Data" / s / f"NOISY_SRGB_{k}.PNG", 10 * i + 1)
    pairs = read_sidd_medium(tmp_path)
    assert len(pairs) == 4
    for noisy, clean in pairs:
        assert noisy.parent == clean.parent
        assert noisy.name.replace("NOISY", "GT") == clean.name
    assert [p[1].parent.name for p in pairs] == [scenes[0]] * 2 + [scenes[1]] * 2
    assert read_sidd_medium(tmp_path / "Data" / scenes[1]) == pairs[2:]
    (tmp_path / "Data" / scenes[0] / "NOISY_SRGB_011.PNG").unlink()
    with pytest.raises(DataFormatError, match="GT_SRGB_011"):
        read_sidd_medium(tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(MissingDataError, match="GT_SRGB"):
        read_sidd_medium(tmp_path / "empty")
    with pytest.raises(MissingDataError, match="not found"):
        read_sidd_medium(tmp_path / "nowhere")


def test_crop_layout_reader(tmp_path):
    for name in ("0_0.png", "0_1.png"):
        _png(tmp_path / "train" / "input_crops" / name, 5)
        _png(tmp_path / "train" / "target_crops" / name, 6)
    pairs = read_pairs(tmp_path)
    assert [(a.name, b.name) for a, b in pairs] == [("0_0.png", "0_0.png"), ("0_1.png", "0_1.png")]
    _png(tmp_path / "val" / "SIDD" / "input_crops" / "1_0.png", 5)  # Restormer's val/SIDD/ folder
    _png(tmp_path / "val" / "SIDD" / "target_crops" / "1_0.png", 6)
    assert [a.parent.parent.name for a, _ in read_pairs(tmp_path, "val")] == ["SIDD"]


def test_validation_blocks(tmp_path):
    sio = pytest.importorskip("scipy.io")
    rng = np.random.default_rng(0)
    noisy = rng.integers(0, 256, (2, 3, 4, 4, 3), dtype=np.uint8)
    clean = rng.integers(0, 256, (2, 3, 4, 4, 3), dtype=np.uint8)
    sio.savemat(tmp_path / "ValidationNoisyBlocksSrgb.mat", {"ValidationNoisyBlocksSrgb": noisy})
    sio.savemat(tmp_path / "ValidationGtBlocksSrgb.mat", {"ValidationGtBlocksSrgb": clean})
    a, b = read_sidd_blocks(
        tmp_path / "ValidationNoisyBlocksSrgb.mat", tmp_path / "ValidationGtBlocksSrgb.mat"
    )
    assert a.shape == b.shape == (6, 4, 4, 3)
    np.testing.assert_array_equal(a[4], noisy[1, 1][..., ::-1])  # RGB blocks come back as BGR
    np.testing.assert_array_equal(b[0], clean[0, 0][..., ::-1])
    sio.savemat(tmp_path / "wrong.mat", {"other": clean})
    with pytest.raises(DataFormatError, match="ValidationGtBlocksSrgb"):
        read_sidd_blocks(tmp_path / "ValidationNoisyBlocksSrgb.mat", tmp_path / "wrong.mat")
    with pytest.raises(MissingDataError, match="not found"):
        read_sidd_blocks(tmp_path / "missing.mat", tmp_path / "wrong.mat")
