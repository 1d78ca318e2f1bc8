"""The runner and the results layout against hostile names, colliding names, long names, an interrupted
``--overwrite`` and a damaged manifest: nothing lands outside the results root, no sequence's files
overwrite another's, and no other chain's files are ever counted as done."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from nighttrack.errors import DataFormatError, InputContractError
from nighttrack.results import list_result_sequences, read_results, read_times, result_path, write_results
from nighttrack.runner import run_benchmark
from tests.core.runner_fixtures import CentroidFactory, memory_sequence


def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def test_hostile_sequence_names_fail_alone_and_nothing_is_written_outside(tmp_path):
    root, results = tmp_path / "a" / "b" / "c", tmp_path / "a" / "b" / "c" / "results"
    victim = tmp_path / "VICTIM.txt"
    victim.write_text("precious\n")
    names = ["../../../X", str(tmp_path / "VICTIM"), "..", "ok"]
    seqs = [memory_sequence(n, n=4) for n in names]
    summary = run_benchmark(CentroidFactory(), seqs, results, "toy", "t", executor="serial")
    assert summary.done == ["ok"] and sorted(summary.failed) == sorted(names[:3])
    assert all("not usable as a file name" in m for m in summary.failed.values())
    assert victim.read_text() == "precious\n"
    assert _files(tmp_path) == sorted(
        ["VICTIM.txt", "a/b/c/results/toy/t/ok.txt", "a/b/c/results/toy/t/times/ok_time.txt"]
    )
    assert root.exists()


@pytest.mark.parametrize("run_name", ["../..", "/tmp/elsewhere", "a/b", ""])
def test_hostile_run_name_is_refused_before_anything_is_written(tmp_path, run_name):
    results = tmp_path / "results"
    with pytest.raises(InputContractError, match="run name"):
        run_benchmark(CentroidFactory(), [memory_sequence("s", n=3)], results, "toy", run_name, manifest={})
    assert not tmp_path.joinpath("results").exists() and _files(tmp_path) == []


def test_write_results_refuses_names_and_symlinks_out_of_the_root(tmp_path):
    boxes = np.ones((2, 4))
    for bad in (("../x", "t", "s"), ("b", "..", "s"), ("b", "t", "/etc/x")):
        with pytest.raises(InputContractError, match="not usable as a file name"):
            write_results(tmp_path / "r", *bad, boxes)
    (tmp_path / "r" / "b").mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "r" / "b" / "t").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(InputContractError, match="outside"):
        write_results(tmp_path / "r", "b", "t", "s", boxes)
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_a_245_character_sequence_name_is_written_and_the_others_too(tmp_path):
    long = "n" * 245
    seqs = [memory_sequence(long, n=4), memory_sequence("short", n=4)]
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial")
    assert sorted(summary.done) == sorted([long, "short"]) and not summary.failed
    path = result_path(tmp_path, "toy", "t", long)
    assert read_results(path).shape == (4, 4) and len(read_times(path)) == 4
    assert not [p for p in tmp_path.rglob(".*")]  # no temporary file left


def test_sequences_car_and_car_time_keep_their_own_files(tmp_path):
    seqs = [memory_sequence("car", n=5, speed=1.0), memory_sequence("car_time", n=7, speed=2.0)]
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial")
    assert sorted(summary.done) == ["car", "car_time"]
    folder = tmp_path / "toy" / "t"
    assert read_results(folder / "car.txt").shape == (5, 4)
    assert read_results(folder / "car_time.txt").shape == (7, 4)  # not car's times
    assert len(read_times(folder / "car.txt")) == 5 and len(read_times(folder / "car_time.txt")) == 7
    assert list_result_sequences(folder) == ["car", "car_time"]
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial")
    assert sorted(summary.skipped) == ["car", "car_time"]  # both complete: resumed, not rerun


def test_times_written_beside_by_an_older_run_move_into_times(tmp_path):
    folder = tmp_path / "toy" / "t"
    folder.mkdir(parents=True)
    (folder / "old.txt").write_text("1,2,3,4\n1,2,3,4\n")
    (folder / "old_time.txt").write_text("0.5\n0.25\n")
    assert list_result_sequences(folder) == ["old"]
    np.testing.assert_array_equal(read_times(folder / "old.txt"), [0.5, 0.25])
    write_results(tmp_path, "toy", "t", "new", np.ones((3, 4)), np.full(3, 0.1))
    assert not (folder / "old_time.txt").exists()
    np.testing.assert_array_equal(read_times(folder / "old.txt"), [0.5, 0.25])
    assert len(read_times(folder / "new.txt")) == 3 and list_result_sequences(folder) == ["new", "old"]


class _StopAfterFirst:
    def __init__(self):
        self.seen = []

    def __call__(self, outcome):
        self.seen.append(outcome.name)
        raise KeyboardInterrupt


def test_interrupted_overwrite_never_counts_the_other_chains_files_as_done(tmp_path):
    seqs = [memory_sequence(f"seq{i}", n=4, speed=1.0 + i) for i in range(4)]
    chain_a, chain_b = {"tracker": "A"}, {"tracker": "B"}
    run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "shared", executor="serial", manifest=chain_a)
    stop = _StopAfterFirst()
    with pytest.raises(KeyboardInterrupt):  # Ctrl-C after chain B's first sequence
        run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "shared", executor="serial",
                      manifest=chain_b, overwrite=True, on_outcome=stop)  # fmt: skip
    first = stop.seen[0]
    manifest = json.loads((tmp_path / "toy" / "shared" / "manifest.json").read_text())
    assert manifest["chain"] == chain_b
    assert manifest["stale"] == sorted(s.name for s in seqs if s.name != first)
    # the resume of chain B reruns chain A's three files; only B's own first sequence is done
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "shared", executor="serial",
                            manifest=chain_b)  # fmt: skip
    assert summary.skipped == [first] and sorted(summary.done) == sorted(manifest["stale"])
    assert "stale" not in json.loads((tmp_path / "toy" / "shared" / "manifest.json").read_text())
    with pytest.raises(InputContractError, match="another chain"):  # chain A cannot take them back
        run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "shared", manifest=chain_a)


def test_a_manifest_that_is_a_fifo_is_named_not_waited_on(tmp_path):
    seqs = [memory_sequence("seq0", n=4)]
    run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial", manifest={"tracker": "A"})
    path = tmp_path / "toy" / "t" / "manifest.json"
    path.unlink()
    os.mkfifo(path)  # reading it would block until a writer came
    with pytest.raises(DataFormatError, match=r"manifest\.json: unreadable manifest \(manifest is a FIFO"):
        run_benchmark(
            CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial", manifest={"tracker": "A"}
        )


def test_a_truncated_manifest_stops_the_run_naming_the_file_and_the_way_out(tmp_path):
    seqs = [memory_sequence(f"seq{i}", n=4) for i in range(2)]
    run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial", manifest={"tracker": "A"})
    path = tmp_path / "toy" / "t" / "manifest.json"
    path.write_text(path.read_text()[:20])
    for chain in ({"tracker": "A"}, {"tracker": "B"}):
        with pytest.raises(DataFormatError) as info:
            run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial", manifest=chain)
        message = str(info.value)
        assert str(path) in message and "--overwrite" in message and "\n" not in message
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial",
                            manifest={"tracker": "B"}, overwrite=True)  # fmt: skip
    assert sorted(summary.done) == ["seq0", "seq1"]
    assert json.loads(path.read_text())["chain"] == {"tracker": "B"}


def test_results_without_a_manifest_are_not_adopted_by_a_chain(tmp_path):
    seqs = [memory_sequence("seq0", n=4)]
    run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial")  # no manifest
    with pytest.raises(InputContractError, match="without a manifest.json"):
        run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial", manifest={"x": 1})
    summary = run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial",
                            manifest={"x": 1}, overwrite=True)  # fmt: skip
    assert summary.done == ["seq0"]


def test_overwrite_of_some_sequences_marks_only_what_the_chain_does_not_own(tmp_path):
    seqs = [memory_sequence(f"seq{i}", n=4) for i in range(3)]
    run_benchmark(CentroidFactory(), seqs, tmp_path, "toy", "t", executor="serial", manifest={"c": "A"})
    path = tmp_path / "toy" / "t" / "manifest.json"
    run_benchmark(CentroidFactory(), seqs[:1], tmp_path, "toy", "t", executor="serial", manifest={"c": "A"},
                  overwrite=True)  # fmt: skip
    assert "stale" not in json.loads(path.read_text())  # the same chain's other files stay its own
    run_benchmark(CentroidFactory(), seqs[:1], tmp_path, "toy", "t", executor="serial", manifest={"c": "B"},
                  overwrite=True)  # fmt: skip
    assert json.loads(path.read_text())["stale"] == ["seq1", "seq2"]  # chain A's, under chain B's name
