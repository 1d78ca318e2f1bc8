"""``nighttrack data synth-benchmark`` / ``synth-pairs`` through the CLI entry point."""

from __future__ import annotations

import json

from nighttrack.synthdark.pairs import read_pairs

from nighttrack.cli import main


def test_synth_pairs_command(tmp_path, capsys):
    out = tmp_path / "pairs"
    argv = ["data", "synth-pairs", "--out", str(out), "--count", "4", "--size", "16", "--mode", "enhanced"]
    assert main(argv) == 0
    assert "4 enhanced pairs" in capsys.readouterr().out
    assert len(read_pairs(out)) + len(read_pairs(out, "val")) == 4
    assert main(argv) == 2  # exists: a one-line error, no traceback
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and "--force" in err[0]


def test_synth_benchmark_command(tmp_path, capsys):
    out = tmp_path / "bench"
    argv = [
        "data",
        "synth-benchmark",
        "--out",
        str(out),
        "--sequences",
        "1",
        "--frames",
        "3",
        "--size",
        "96x64",
    ]
    assert main([*argv, "--light", "0.02", "--seed", "3", "--shot-model", "poisson"]) == 0
    manifest = json.loads((out / "synthdark.json").read_text())
    assert manifest["seed"] == 3 and manifest["size"] == [96, 64] and manifest["shot_model"] == "poisson"
    assert manifest["sequences"][0]["light"] == 0.02
    assert len(list((out / "data_seq").rglob("*.jpg"))) == 3
    # the noise-free copy of the same benchmark (fixed light: the manifest's light is reused)
    assert main(["data", "synth-clean-copy", str(out)]) == 0
    assert len(list((out / "clean" / "data_seq").rglob("*.jpg"))) == 3
    capsys.readouterr()
    assert main(["data", "synth-clean-copy", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["data", "synth-clean-copy", str(out), "--target", "camera"]) == 0
    assert len(list((out / "clean-camera" / "data_seq").rglob("*.jpg"))) == 3
    argv = ["data", "synth-pairs", "--out", str(tmp_path / "p"), "--count", "2", "--size", "16"]
    assert main([*argv, "--clean-target", "camera"]) == 2  # sidd mode has no camera target
    assert "--mode scene" in capsys.readouterr().err
    assert main(["data", "synth-benchmark", "--out", str(tmp_path / "x"), "--size", "96by64"]) == 2
    assert "--size" in capsys.readouterr().err
    assert main(["data", "synth-benchmark", "--out", str(tmp_path / "x"), "--preset", "huge"]) == 2
    assert "mini" in capsys.readouterr().err
