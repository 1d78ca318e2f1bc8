"""``nighttrack eval`` with hostile names: a pysot JSON key or ``--name`` never sends a write outside
``--results``; the error is one line naming the file and the key or option."""

from __future__ import annotations

import json

import pytest

from nighttrack.cli import main
from tests.commands.bench_fixture import make_benchmark

pytest.importorskip("nighttrack.trackers")


def _hostile_index(tmp_path):
    """A pysot JSON index over the tiny benchmark's seq0 frames, under three keys: two hostile, one not."""
    bench = make_benchmark(tmp_path / "data", sequences=1, frames=4)
    frames = sorted(p.relative_to(bench).as_posix() for p in (bench / "data_seq" / "seq0").glob("*.jpg"))
    gt = [[float(v) for v in line.split(",")] for line in (bench / "anno" / "seq0.txt").read_text().split()]
    victim = tmp_path / "VICTIM"
    record = {"img_names": frames, "gt_rect": gt, "attr": []}
    index = {"../../../X": record, str(victim): record, "seq0": record}
    (bench / "hostile.json").write_text(json.dumps(index))
    (tmp_path / "VICTIM.txt").write_text("precious\n")
    return bench / "hostile.json"


def _outside(tmp_path, results):
    return sorted(
        p
        for p in tmp_path.rglob("*.txt")
        if results not in p.parents and "data" not in p.relative_to(tmp_path).parts
    )


def test_hostile_pysot_keys_are_refused_or_skipped_never_written(tmp_path, capsys):
    index = _hostile_index(tmp_path)
    results = tmp_path / "a" / "b" / "c" / "res"
    argv = ["eval", "--tracker", "identity", "--benchmark", str(index), "--results", str(results)]
    assert main([*argv, "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(index) in err[0] and "'../../../X'" in err[0] and "file name" in err[0]
    assert not results.exists()
    assert main([*argv, "--workers", "1", "--skip-bad"]) == 0
    assert "1 run, 0 already done, 0 failed" in capsys.readouterr().out
    assert (results / "hostile" / "identity" / "seq0.txt").is_file()
    assert _outside(tmp_path, results) == [tmp_path / "VICTIM.txt"]
    assert (tmp_path / "VICTIM.txt").read_text() == "precious\n"


@pytest.mark.parametrize("name", ["../..", "../../../elsewhere", "ABS/victim-run"])
def test_eval_name_that_is_not_one_file_name_is_a_one_line_error(tmp_path, capsys, name):
    name = name.replace("ABS", str(tmp_path / "abs"))  # absolute, but inside the test's folder
    bench = make_benchmark(tmp_path, sequences=1, frames=3)
    results = tmp_path / "deep" / "res"
    argv = ["eval", "--tracker", "identity", "--benchmark", str(bench), "--results", str(results)]
    assert main([*argv, "--name", name]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--name" in err[0] and "not usable as a file name" in err[0]
    assert not results.exists() and not (tmp_path / "deep" / "toybench").exists()


def test_results_inside_the_benchmark_folder_are_refused(tmp_path, capsys):
    bench = make_benchmark(tmp_path / "data", sequences=1, frames=4)
    before = sorted(p.relative_to(bench) for p in bench.rglob("*"))
    argv = ["eval", "--tracker", "identity", "--benchmark", str(bench), "--results", str(bench / "res")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--results" in err[0] and "inputs are never overwritten" in err[0]
    assert sorted(p.relative_to(bench) for p in bench.rglob("*")) == before
