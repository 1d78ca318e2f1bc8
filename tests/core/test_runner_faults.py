"""The runner under system faults: a full disk stops the run with nothing half-written; a rerun finishes."""

from __future__ import annotations

import errno
import json
import os
from contextlib import contextmanager
from pathlib import Path

import pytest

from nighttrack import io as nio
from nighttrack.runner import run_benchmark
from tests.core.runner_fixtures import CentroidFactory, memory_sequence

_bench = pytest.importorskip("nighttrack.benchmarks", reason="benchmarks package not importable")
if not hasattr(_bench, "write_results"):
    pytest.skip("nighttrack.benchmarks has no results-file API yet", allow_module_level=True)
from nighttrack.benchmarks import read_results, result_path  # noqa: E402


def _sequences(k: int = 4, n: int = 8):
    return [memory_sequence(f"seq{i}", n=n, speed=1.0 + i) for i in range(k)]


def _full_disk(state: dict, real=nio.atomic_open):
    """``atomic_open`` whose writes fail with ENOSPC (no file name, as ``write`` gives) while full."""

    @contextmanager
    def full(path, mode="w", **kwargs):
        with real(path, mode, **kwargs) as f:
            if state["full"] and Path(path).name != "manifest.json":
                f.write("1,2,")  # part of the file reaches the disk, then it is full
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            yield f

    return full


@pytest.mark.parametrize("executor, workers", [("serial", 1), ("process", 2)])
def test_full_disk_stops_the_run_keeps_manifest_and_rerun_finishes(tmp_path, monkeypatch, executor, workers):
    state = {"full": False}
    written = []

    def after(outcome):  # the disk fills up after the second sequence
        written.append(outcome.name)
        if len(written) == 2:
            state["full"] = True

    monkeypatch.setattr(nio, "atomic_open", _full_disk(state))
    chain = {"tracker": "centroid"}
    seqs = _sequences()
    with pytest.raises(OSError) as info:
        run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor=executor, workers=workers,
                      manifest=chain, on_outcome=after)  # fmt: skip
    assert info.value.errno == errno.ENOSPC
    run = tmp_path / "toy" / "t"
    assert run in Path(info.value.filename).parents  # the error names the file it could not write
    complete = sorted(p.stem for p in run.glob("seq?.txt"))
    assert complete == sorted(written[:2])
    for name in complete:
        assert read_results(result_path(tmp_path, "toy", "t", name)).shape == (8, 4)
    assert not [p for p in run.rglob(".*")]  # no temporary or half-written file
    assert json.loads((run / "manifest.json").read_text())["chain"] == chain

    state["full"] = False  # space freed: the rerun does the rest
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor=executor, workers=workers,
                            manifest=chain)  # fmt: skip
    assert sorted(summary.skipped) == complete and len(summary.done) == 2 and not summary.failed
    assert sorted(p.stem for p in run.glob("seq?.txt")) == [s.name for s in seqs]
