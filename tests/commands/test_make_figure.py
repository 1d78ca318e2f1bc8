"""``scripts/make_figure.py`` on a results folder with a partial run: left out by name, never a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from nighttrack.benchmarks import load_benchmark, write_results

from tests.commands.bench_fixture import make_benchmark

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "make_figure.py"
pytest.importorskip("nighttrack.trackers")


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *argv], capture_output=True, text=True, timeout=300)


def test_make_figure_leaves_partial_runs_out_and_errors_in_one_line(tmp_path):
    root = make_benchmark(tmp_path, sequences=2, frames=4)
    bench = load_benchmark(root)
    res = tmp_path / "res"
    for s in bench:
        write_results(res, bench.name, "full", s.name, np.nan_to_num(s.groundtruth))
    write_results(res, bench.name, "part", "seq1", np.nan_to_num(bench["seq1"].groundtruth))
    common = ["--results", str(res), "--benchmark", str(root), "--enhancer", "gamma", "--denoiser", "none",
              "--frame", "1"]  # fmt: skip
    out = tmp_path / "fig.png"
    done = _run(*common, "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "left out (results for only some of the sequences): part" in done.stderr
    assert out.is_file() and out.with_suffix(".pdf").is_file()
    # the partial run named on its own: a one-line error naming the missing file, no traceback
    bad = _run(*common, "--trackers", "part", "--out", str(tmp_path / "bad.png"))
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    lines = bad.stderr.strip().splitlines()
    assert lines[-1].startswith("make_figure.py: error: ") and "seq0" in lines[-1]
