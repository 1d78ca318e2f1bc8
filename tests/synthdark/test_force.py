"""``data synth-benchmark|synth-pairs --out DIR --force`` replace only what the generator wrote: never the
current folder (or one above it), never a folder without the generator's manifest or holding anything
else; the temporary folder is built beside DIR."""

from __future__ import annotations

import os

import pytest

from nighttrack.cli import main

TINY = ["--sequences", "1", "--frames", "2", "--size", "32x32"]


def _bench(out, *extra):
    return main(["data", "synth-benchmark", "--out", str(out), *TINY, *extra])


def _one_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("out", [".", "..", "{cwd}"])
def test_force_never_removes_the_current_folder(tmp_path, monkeypatch, capsys, out):
    work = tmp_path / "work"
    work.mkdir()
    (work / "thesis.tex").write_text("years of work")
    monkeypatch.chdir(work)
    out = out.format(cwd=work)
    for extra in ([], ["--force"]):
        assert _bench(out, *extra) == 2
        assert "current folder" in _one_line(capsys) or not extra
    assert sorted(os.listdir(work)) == ["thesis.tex"] and (work / "thesis.tex").read_text() == "years of work"
    assert sorted(os.listdir(tmp_path)) == ["work"]  # no temporary folder left anywhere


def test_force_refuses_a_folder_the_generator_did_not_write(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "photo.jpg").write_bytes(b"mine")
    assert _bench(mine, "--force") == 2
    assert "did not write" in _one_line(capsys)
    assert sorted(os.listdir(mine)) == ["photo.jpg"]


def test_force_replaces_a_generated_benchmark_but_not_one_holding_extra_files(tmp_path, capsys):
    out = tmp_path / "bench"
    assert _bench(out) == 0
    assert _bench(out, "--force", "--seed", "1") == 0
    assert sorted(os.listdir(tmp_path)) == ["bench"]  # built beside, renamed, nothing left over
    (out / "my_results.csv").write_text("keep")
    capsys.readouterr()
    assert _bench(out, "--force") == 2
    assert "my_results.csv" in _one_line(capsys)
    assert (out / "my_results.csv").read_text() == "keep" and (out / "synthdark.json").is_file()


def test_pairs_force_refuses_a_folder_the_generator_did_not_write(tmp_path, capsys):
    out = tmp_path / "pairs"
    argv = ["data", "synth-pairs", "--out", str(out), "--count", "2", "--size", "16", "--mode", "enhanced"]
    out.mkdir()
    (out / "train").mkdir()
    (out / "train" / "mine.png").write_bytes(b"mine")
    assert main([*argv, "--force"]) == 2
    assert "did not write" in _one_line(capsys)
    assert (out / "train" / "mine.png").read_bytes() == b"mine"
    (out / "train" / "mine.png").unlink()
    (out / "train").rmdir()
    assert main(argv) == 0 and main([*argv, "--force"]) == 0
