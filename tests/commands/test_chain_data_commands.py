"""``nighttrack data chain-pairs`` / ``data dark-images`` and ``nighttrack enhance-eval``: tiny sets."""

from __future__ import annotations

import json

import cv2
import pytest
from nighttrack.synthdark import generate as gen

from nighttrack.cli import main


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    return gen.generate_benchmark(tmp_path_factory.mktemp("b") / "sd", sequences=2, frames=5, seed=0,
                                  size=(96, 64))  # fmt: skip


def test_enhancer_images_and_pairs(bench, tmp_path, capsys):
    assert main(["data", "chain-pairs", "enhancer-images", "--benchmark", str(bench), "--stride", "2",
                 "--out", str(tmp_path / "img")]) == 0  # fmt: skip
    images = sorted((tmp_path / "img").glob("*.jpg"))
    assert len(images) == 2 * 3  # frames 1, 3, 5 of each sequence
    first = sorted((bench / "data_seq").iterdir())[0]
    assert images[0].read_bytes() == sorted(first.glob("*.jpg"))[0].read_bytes()  # copied as stored
    assert json.loads((tmp_path / "img" / "chain-pairs.json").read_text())["count"] == 6
    out = tmp_path / "pairs"
    assert main(["data", "chain-pairs", "enhancer-pairs", "--benchmark", str(bench), "--stride", "5",
                 "--size", "48", "--out", str(out)]) == 0  # fmt: skip
    dark, day = sorted((out / "dark").glob("*.png")), sorted((out / "day").glob("*.png"))
    assert [p.name for p in dark] == [p.name for p in day] and len(dark) == 2
    d, n = cv2.imread(str(day[0])), cv2.imread(str(dark[0]))
    assert d.shape == n.shape == (32, 48, 3) and d.mean() > n.mean()  # daylight is brighter
    capsys.readouterr()
    # enhance-eval on them: one row per enhancer, JSON with the same numbers
    assert main(["enhance-eval", "--pairs", str(out), "--json", str(tmp_path / "e.json")]) == 0
    text = capsys.readouterr().out
    assert "2 pairs" in text and "| gamma (adaptive)" in text
    rows = {r["name"]: r for r in json.loads((tmp_path / "e.json").read_text())["rows"]}
    assert rows["none"]["brightness"] < rows["gamma (adaptive)"]["brightness"]
    assert rows["none"]["psnr"] != rows["dce ours (s=12)"]["psnr"]


def test_chain_pairs_errors_are_one_line(bench, tmp_path, capsys):
    assert main(["data", "chain-pairs", "enhancer-images", "--benchmark", str(tmp_path), "--out",
                 str(tmp_path / "o")]) == 2  # fmt: skip
    assert "data_seq: no such folder" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "mine.txt").write_text("a user's file")
    assert main(["data", "chain-pairs", "enhancer-pairs", "--benchmark", str(bench), "--out",
                 str(tmp_path / "full")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "exists and is not an empty folder" in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "full" / "mine.txt").read_text() == "a user's file"
    assert main(["data", "chain-pairs", "enhancer-images", "--benchmark", str(bench), "--stride", "0",
                 "--out", str(tmp_path / "s")]) == 2  # fmt: skip
    assert "--stride" in capsys.readouterr().err


def test_cgd_pairs_enhance_both_crops(tmp_path, capsys):
    from nighttrack.synthdark import generate_pairs, read_pairs

    src = generate_pairs(tmp_path / "scene", 4, size=32, mode="sidd", seed=0, val_fraction=0.25)
    out = tmp_path / "cgd"
    assert main(["data", "chain-pairs", "cgd-pairs", "--benchmark", str(src), "--enhancer", "gamma",
                 "--half", "--out", str(out)]) == 0  # fmt: skip
    assert "4 pairs" in capsys.readouterr().out
    pairs = read_pairs(out, "train") + read_pairs(out, "val")
    assert len(pairs) == 4
    noisy_src = read_pairs(src, "train")[0][0]
    a, b = cv2.imread(str(noisy_src)), cv2.imread(str(out / "train" / "input_crops" / noisy_src.name))
    assert b.shape == (16, 16, 3) and b.mean() != pytest.approx(cv2.resize(a, (16, 16)).mean(), abs=0.5)


def test_dark_images_and_errors(tmp_path, capsys):
    out = tmp_path / "dark"
    assert main(["data", "dark-images", "--out", str(out), "--split", "val", "--crops", "1", "--size",
                 "32"]) == 0  # fmt: skip
    dark, day = sorted((out / "dark").glob("*.png")), sorted((out / "day").glob("*.png"))
    assert len(dark) == len(day) >= 1
    assert cv2.imread(str(dark[0])).mean() < cv2.imread(str(day[0])).mean()
    capsys.readouterr()
    assert main(["enhance-eval", "--pairs", str(tmp_path / "nothing")]) == 2
    assert "no .png pairs" in capsys.readouterr().err
    assert main(["enhance-eval", "--pairs", str(out), "--extra", "nolabel"]) == 2
    assert "expected LABEL=WEIGHTS" in capsys.readouterr().err
    assert main(["enhance-eval", "--pairs", str(out), "--official", str(tmp_path / "Epoch99.pth")]) == 2
    assert "no such file" in capsys.readouterr().err
