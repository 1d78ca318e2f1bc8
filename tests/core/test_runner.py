"""The runner: frame loop, results files, resume, atomicity, parallel == serial, corrupt frames, Ctrl-C."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nighttrack.errors import InputContractError
from nighttrack.loop import run_sequence, sequence_seed
from nighttrack.manifest import write_manifest
from nighttrack.runner import RunSummary, run_benchmark
from tests.core.runner_fixtures import (
    CentroidFactory,
    CentroidTracker,
    FailingFactory,
    InterruptingFactory,
    file_sequence,
    memory_sequence,
)

_bench = pytest.importorskip("nighttrack.benchmarks", reason="benchmarks package not importable")
if not hasattr(_bench, "write_results"):  # the results-file API of the benchmarks part
    pytest.skip("nighttrack.benchmarks has no results-file API yet", allow_module_level=True)
from nighttrack.benchmarks import read_results, result_path  # noqa: E402


def _sequences(k: int = 4, n: int = 8):
    return [memory_sequence(f"seq{i}", n=n, speed=1.0 + i) for i in range(k)]


def test_run_sequence_tracks_and_times():
    seq = memory_sequence("a", n=7, speed=2.0)
    tracker = CentroidTracker()
    boxes, times = run_sequence(tracker, seq)
    assert boxes.shape == (7, 4) and times.shape == (7,)
    np.testing.assert_array_equal(boxes[0], seq.groundtruth[0])  # frame 0 is the initial box
    np.testing.assert_allclose(boxes, seq.groundtruth, atol=1.0)  # the toy tracker follows the square
    assert tracker.calls == 6
    assert (times >= 0).all() and times.sum() > 0


def test_run_sequence_progress_counts_every_frame():
    seen = []
    run_sequence(CentroidTracker(), memory_sequence("a", n=23), progress=seen.append)
    assert sum(seen) == 23 and len(seen) == 3  # every 10 frames and at the end


def test_run_sequence_bad_first_box():
    seq = memory_sequence("a", n=3)
    seq.groundtruth[0] = np.nan
    with pytest.raises(InputContractError, match="first box"):
        run_sequence(CentroidTracker(), seq)
    empty = memory_sequence("b", n=0)
    with pytest.raises(InputContractError, match="no frames"):
        run_sequence(CentroidTracker(), empty)


def test_sequence_seed_depends_on_name_only():
    assert sequence_seed("x") == sequence_seed("x") != sequence_seed("y")
    assert sequence_seed("x", 1) != sequence_seed("x", 0)


def test_benchmark_writes_results_then_resumes(tmp_path):
    seqs = _sequences(3)
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "centroid", executor="serial")
    assert isinstance(summary, RunSummary)
    assert sorted(summary.done) == ["seq0", "seq1", "seq2"] and not summary.failed
    assert summary.frames == 24 and summary.fps > 0
    assert summary.throughput == pytest.approx(24 / summary.wall_seconds)
    text = summary.text()  # both speeds, each labelled with what it divides
    assert f"{summary.throughput:.1f} fps throughput (frames / wall s)" in text
    assert f"{summary.fps:.1f} fps per worker (frames / tracker s)" in text
    for seq in seqs:
        path = result_path(tmp_path, "toy", "centroid", seq.name)
        rows = read_results(path)
        assert rows.shape == (8, 4)
        np.testing.assert_allclose(rows, seq.groundtruth, atol=1.0)
        assert (path.parent / "times" / f"{seq.name}_time.txt").is_file()
    # a rerun skips everything
    again = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "centroid", executor="serial")
    assert again.done == [] and sorted(again.skipped) == ["seq0", "seq1", "seq2"]
    # an incomplete file is redone; overwrite redoes all
    path = result_path(tmp_path, "toy", "centroid", "seq1")
    path.write_text("\n".join(path.read_text().splitlines()[:3]) + "\n")
    redo = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "centroid", executor="serial")
    assert redo.done == ["seq1"]
    assert read_results(path).shape == (8, 4)
    full = run_benchmark(
        CentroidFactory(), seqs, tmp_path, "toy", "centroid", overwrite=True, executor="serial"
    )
    assert sorted(full.done) == ["seq0", "seq1", "seq2"]


@pytest.mark.parametrize("workers", [2, 3])
def test_parallel_equals_serial(tmp_path, workers):
    seqs = _sequences(4)
    factory = CentroidFactory(jitter=2.0)  # random jitter: equal only if every sequence is seeded alike
    run_benchmark(factory, seqs, tmp_path / "s", "toy", "t", executor="serial")
    par = run_benchmark(factory, seqs, tmp_path / "p", "toy", "t", executor="process", workers=workers)
    assert sorted(par.done) == [s.name for s in seqs]
    for seq in seqs:
        a = result_path(tmp_path / "s", "toy", "t", seq.name).read_bytes()
        b = result_path(tmp_path / "p", "toy", "t", seq.name).read_bytes()
        assert a == b
    # the jitter is real: a different seed gives different boxes
    run_benchmark(factory, seqs, tmp_path / "o", "toy", "t", executor="serial", seed=1)
    assert result_path(tmp_path / "o", "toy", "t", "seq0").read_bytes() != a or len(seqs) == 0


@pytest.mark.parametrize("executor", ["serial", "process"])
def test_corrupt_frame_fails_only_its_sequence(tmp_path, executor):
    seqs = [file_sequence(tmp_path / "data", f"s{i}") for i in range(3)]
    bad = seqs[1].frames[3]
    bad.write_bytes(b"this is not a png")
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path / "res", "toy", "t", executor=executor)
    assert sorted(summary.done) == ["s0", "s2"]
    assert list(summary.failed) == ["s1"] and str(bad) in summary.failed["s1"]
    assert "FAILED s1" in summary.text() and str(bad) in summary.text()
    assert not result_path(tmp_path / "res", "toy", "t", "s1").exists()
    folder = result_path(tmp_path / "res", "toy", "t", "s0").parent
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no temporary leftovers


def test_serial_run_restores_the_thread_count(tmp_path):
    import torch

    torch.set_num_threads(2)
    try:
        run_benchmark(CentroidFactory(), _sequences(1), tmp_path, "toy", "t", executor="serial", threads=1)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(1)


def test_tracker_that_cannot_be_built_fails_every_sequence(tmp_path):
    summary = run_benchmark(FailingFactory(), _sequences(2), tmp_path, "toy", "t", executor="serial")
    assert summary.done == [] and set(summary.failed) == {"seq0", "seq1"}
    assert "no network here" in summary.failed["seq0"]


def test_ctrl_c_keeps_finished_sequences(tmp_path):
    seqs = _sequences(3)
    with pytest.raises(KeyboardInterrupt):
        run_benchmark(InterruptingFactory(stop_on_calls=3), seqs, tmp_path, "toy", "t", executor="serial")
    assert read_results(result_path(tmp_path, "toy", "t", "seq0")).shape == (8, 4)
    assert not result_path(tmp_path, "toy", "t", "seq1").exists()
    assert not result_path(tmp_path, "toy", "t", "seq2").exists()
    # the rerun resumes: seq0 is skipped, the rest is done
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial")
    assert summary.skipped == ["seq0"] and sorted(summary.done) == ["seq1", "seq2"]


def test_interrupt_stops_the_pool(tmp_path):
    seqs = _sequences(4, n=30)
    seen = []

    def stop(outcome):
        seen.append(outcome.name)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", workers=2, on_outcome=stop)
    assert len(seen) == 1
    assert read_results(result_path(tmp_path, "toy", "t", seen[0])).shape == (30, 4)


def test_bad_arguments(tmp_path):
    with pytest.raises(InputContractError, match="executor"):
        run_benchmark(CentroidFactory(), _sequences(1), tmp_path, "toy", "t", executor="threads")
    with pytest.raises(InputContractError, match="workers"):
        run_benchmark(CentroidFactory(), _sequences(1), tmp_path, "toy", "t", workers=0)
    with pytest.raises(InputContractError, match="duplicate"):
        run_benchmark(CentroidFactory(), _sequences(1) * 2, tmp_path, "toy", "t")


def test_manifest_guards_against_mixing_chains(tmp_path):
    chain = {"tracker": "centroid", "weights": None}
    run_benchmark(CentroidFactory(), _sequences(1), tmp_path, "toy", "t", executor="serial", manifest=chain)
    manifest = json.loads((tmp_path / "toy" / "t" / "manifest.json").read_text())
    assert manifest["chain"] == chain and "torch" in manifest["software"]
    write_manifest(tmp_path / "toy" / "t", chain)  # same chain: fine
    with pytest.raises(InputContractError, match="another chain.*weights"):
        run_benchmark(
            CentroidFactory(), _sequences(1), tmp_path, "toy", "t", manifest={**chain, "weights": "x.pth"}
        )
    write_manifest(tmp_path / "toy" / "t", {**chain, "weights": "x.pth"}, overwrite=True)


def test_manifest_of_a_run_before_a_key_existed_still_matches(tmp_path):
    """A key added later (denoise_crops, backend) at its default equals its absence; other values do not."""
    folder = tmp_path / "toy" / "t"
    old = {"tracker": "centroid", "weights": None}  # written before denoise_crops existed
    write_manifest(folder, old)
    write_manifest(folder, {**old, "denoise_crops": "both", "backend": "torch", "onnx_dir": None})
    write_manifest(folder, old)  # and back: a newer manifest holding the default matches an old chain
    with pytest.raises(InputContractError, match="another chain.*denoise_crops"):
        write_manifest(folder, {**old, "denoise_crops": "search"})


def test_dask_local_cluster_equals_serial(tmp_path):
    pytest.importorskip("distributed")
    seqs = _sequences(3)
    factory = CentroidFactory(jitter=2.0)
    run_benchmark(factory, seqs, tmp_path / "s", "toy", "t", executor="serial")
    summary = run_benchmark(factory, seqs, tmp_path / "d", "toy", "t", executor="dask", workers=2)
    assert sorted(summary.done) == [s.name for s in seqs]
    for seq in seqs:
        a = result_path(tmp_path / "s", "toy", "t", seq.name).read_bytes()
        assert a == result_path(tmp_path / "d", "toy", "t", seq.name).read_bytes()
