"""The denoise-eval and train denoiser commands: outputs, JSON, one-line errors."""

from __future__ import annotations

import json

from nighttrack.cli import main
from tests.denoisers.test_train import make_pairs


def test_denoise_eval_table_and_json(tmp_path, capsys):
    root = make_pairs(tmp_path / "p", n=1, val=2)
    out = tmp_path / "scores.json"
    argv = ["denoise-eval", "--data", str(root), "--denoiser", "bilateral", "--option", "diameter=5"]
    argv += ["--denoiser", "cgd", "--weights", "random", "--option", "config=tiny", "--json", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "noisy" in text and "bilateral diameter=5" in text and "cgd weights=random config=tiny" in text
    rows = json.loads(out.read_text())["rows"]
    assert [r["name"] for r in rows] == ["noisy", "bilateral diameter=5", "cgd weights=random config=tiny"]
    assert all(r["images"] == 2 for r in rows) and rows[1]["ms_per_image"] > 0
    assert rows[1]["psnr"] > rows[0]["psnr"]  # the bilateral filter removes some of the noise


def test_command_errors_are_one_line(tmp_path, capsys):
    assert main(["denoise-eval", "--data", str(tmp_path / "missing"), "--denoiser", "nlm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pairs folder not found" in err[0]
    root = make_pairs(tmp_path / "p", n=1)
    assert (
        main(["denoise-eval", "--data", str(root), "--denoiser", "cgd", "--weights", str(tmp_path / "x.pth")])
        == 2
    )
    assert "weights file not found" in capsys.readouterr().err
    code = main(["train", "denoiser", "cgd", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "o")])
    assert code == 2 and "pairs folder not found" in capsys.readouterr().err


def test_denoise_eval_feature_error_left(tmp_path, capsys):
    root = make_pairs(tmp_path / "p", n=1, size=96, val=2)  # the backbone needs 87 px
    out = tmp_path / "scores.json"
    argv = ["denoise-eval", "--data", str(root), "--denoiser", "bilateral", "--feature-tracker", "siamrpnpp"]
    argv += ["--feature-tracker-weights", "random", "--json", str(out)]
    assert main(argv) == 0
    assert "feature error left" in capsys.readouterr().out
    rows = json.loads(out.read_text())["rows"]
    assert rows[0]["feature_left"] == 1.0 and 0.0 <= rows[1]["feature_left"] != 1.0
