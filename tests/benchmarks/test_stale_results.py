"""The report never scores a results file that an interrupted ``--overwrite`` left from another chain."""

from __future__ import annotations

import pytest
from nighttrack.benchmarks import evaluate_tracker, load_benchmark, write_results

from nighttrack.errors import DataFormatError
from nighttrack.manifest import mark_rewritten, write_manifest

from .helpers import make_data_seq


def test_stale_results_are_refused_or_skipped_until_rewritten(tmp_path):
    root = tmp_path / "bench"
    gts = make_data_seq(root, {"a": 4, "b": 5})
    bench = load_benchmark(root)
    for name, gt in gts.items():
        write_results(tmp_path / "res", bench.name, "run", name, gt)
    folder = tmp_path / "res" / bench.name / "run"
    write_manifest(folder, {"chain": "B"}, overwrite=True)  # chain B takes over chain A's folder
    mark_rewritten(folder, "a")  # ... and rewrites only "a" before it is stopped
    with pytest.raises(DataFormatError, match=r"b\.txt: left by the chain run before an interrupted"):
        evaluate_tracker(bench, tmp_path / "res", "run")
    ev = evaluate_tracker(bench, tmp_path / "res", "run", skip_bad=True)
    assert ev.sequences == ["a"] and "stale" in ev.warnings[0]
    mark_rewritten(folder, "b")
    assert evaluate_tracker(bench, tmp_path / "res", "run").sequences == ["a", "b"]
