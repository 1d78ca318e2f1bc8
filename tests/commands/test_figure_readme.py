"""``nighttrack figure readme``: the README figure from existing results; one-line errors otherwise."""

from __future__ import annotations

import shutil

import pytest
from nighttrack.synthdark import generate as gen

from nighttrack.cli import main

pytest.importorskip("nighttrack.trackers")


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    root = tmp_path_factory.mktemp("fig")
    bench = gen.generate_benchmark(root / "sd", sequences=2, frames=6, seed=0, size=(160, 90))
    res = root / "res"
    assert main(["eval", "--benchmark", str(bench), "--results", str(res), "--tracker", "siamrpnpp",
                 "--variant", "alex-narrow", "--enhancer", "gamma", "--workers", "1", "--executor", "serial",
                 "--no-report"]) == 0  # fmt: skip
    return bench, res


def test_figure_readme_writes_png_and_pdf(evaluated, tmp_path, capsys):
    bench, res = evaluated
    out = tmp_path / "fig"
    argv = ["figure", "readme", "--results", str(res), "--benchmark", str(bench), "--tracker", "siamrpnpp",
            "--enhancer", "gamma", "--denoiser", "bilateral", "--frame", "3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "siamrpnpp" in text and (tmp_path / "fig.png").stat().st_size > 1000
    assert (tmp_path / "fig.pdf").is_file()


def test_figure_readme_partial_results_is_one_line(evaluated, tmp_path, capsys):
    bench, res = evaluated
    run = next(p for p in (res / "sd").iterdir() if p.is_dir())
    partial = tmp_path / "partial" / "sd" / run.name
    partial.mkdir(parents=True)
    first = sorted(run.glob("*.txt"))[0]
    partial.joinpath(first.name).write_text(first.read_text())  # one sequence of two
    argv = ["figure", "readme", "--results", str(tmp_path / "partial"), "--benchmark", str(bench),
            "--out", str(tmp_path / "f")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("nighttrack: error:") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "f.png").exists()
    assert main(["figure", "readme", "--results", str(tmp_path / "none"), "--benchmark", str(bench)]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_figure_readme_leaves_partial_runs_out_by_name(evaluated, tmp_path, capsys):
    bench, res = evaluated
    run = next(p for p in (res / "sd").iterdir() if p.is_dir())
    mixed = tmp_path / "mixed"
    shutil.copytree(res, mixed)
    part = mixed / "sd" / "part"
    part.mkdir()
    first = sorted(run.glob("*.txt"))[0]
    part.joinpath(first.name).write_text(first.read_text())  # one sequence of two
    out = tmp_path / "fig"
    argv = ["figure", "readme", "--results", str(mixed), "--benchmark", str(bench), "--enhancer", "gamma",
            "--denoiser", "none", "--frame", "1", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "left out (results for only some of the sequences): part" in captured.err
    assert f"] {run.name}\n" in captured.out and "] part" not in captured.out
    assert (tmp_path / "fig.png").is_file()
    # the partial run asked for by name: one line naming what is missing
    assert main([*argv[:-2], "--runs", "part", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nighttrack: error:")
