"""The README's Python example (examples/quickstart.py) runs and prints real scores."""

from __future__ import annotations

import runpy

import pytest

from tests.commands.bench_fixture import make_benchmark
from tests.conftest import REPO

pytest.importorskip("nighttrack.trackers")


def test_quickstart_runs_and_scores(tmp_path, capsys, monkeypatch):
    bench = make_benchmark(tmp_path, sequences=2, frames=6)
    namespace = runpy.run_path(str(REPO / "examples" / "quickstart.py"))
    scores = namespace["main"](
        [
            "--benchmark",
            str(bench),
            "--sequence",
            "seq1",
            "--tracker",
            "identity",
            "--enhancer",
            "gamma",
            "--denoiser",
            "none",
        ]
    )
    out = capsys.readouterr().out
    assert "identity+gamma on toybench/seq1: 6 frames" in out
    assert set(scores) == {"success_auc", "precision_20", "norm_precision_20"}
    # the identity box stays put while the square moves 2 px per frame: some frames are lost, not all
    assert 0.0 < scores["success_auc"] < 1.0
    assert 0.0 < scores["precision_20"] <= 1.0
