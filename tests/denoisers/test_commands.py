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


def test_train_denoiser_with_a_tracker_task_term(tmp_path, capsys):
    """--task-tracker: the frozen tracker's loss on annotated sequences joins the pixel loss."""
    import csv

    import cv2

    from tests.trackers.helpers import synthetic_sequence

    got = tmp_path / "night" / "train"
    frames, boxes = synthetic_sequence(4, size=(200, 150), start=(50, 40))
    d = got / "GOT-10k_Train_000001"
    d.mkdir(parents=True)
    for i, f in enumerate(frames):
        cv2.imwrite(str(d / f"{i + 1:08d}.jpg"), f)
    (d / "groundtruth.txt").write_text("\n".join(",".join(f"{v:.1f}" for v in b) for b in boxes) + "\n")
    pairs = make_pairs(tmp_path / "p", n=2, size=48)
    argv = ["-q", "train", "denoiser", "cgd", "--data", str(pairs), "--preset", "smoke", "--config", "tiny"]
    argv += ["--task-tracker", "siamrpnpp", "--task-tracker-weights", "random", "--task-enhancer", "gamma"]
    assert main([*argv, "--out", str(tmp_path / "x"), "--task-weight", "0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--task-data" in err[0]
    argv += ["--task-data", str(got), "--task-batch", "1", "--task-weight", "0.5", "--steps", "2"]
    assert main([*argv, "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    with open(tmp_path / "o" / "log.csv") as f:
        rows = list(csv.DictReader(f))
    task = float(rows[-1]["task"])
    assert task > 0 and float(rows[-1]["loss"]) > 0.5 * task
