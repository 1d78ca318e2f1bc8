"""Hostile benchmarks through the CLI: FIFO and /dev/zero annotations, inf ground truth, wrong JSON types,
long lines, LaTeX names, conflicting flags. Each is a one-line error naming the file, key or option."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from nighttrack.benchmarks import audit_benchmark, load_benchmark, write_results
from nighttrack.benchmarks.benchmark import Benchmark

from nighttrack.cli import main
from nighttrack.errors import DataFormatError
from nighttrack.reports import report
from nighttrack.tables import latex_escape
from nighttrack.types import TrackSequence

from .helpers import make_data_seq, write_image

ROOT = Path(__file__).resolve().parents[2]


def _cli(args: list[str], timeout: float = 60, memory: int | None = None) -> subprocess.CompletedProcess:
    """``python -m nighttrack ARGS`` in a child (killed after ``timeout`` s; ``memory``: its RLIMIT_AS)."""

    def limit():
        if memory is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return subprocess.run(
        [sys.executable, "-m", "nighttrack", *args], cwd=ROOT, capture_output=True, text=True,
        timeout=timeout, preexec_fn=limit,
    )  # fmt: skip


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("nighttrack: error: "), err
    return lines[0]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_fifo_annotation_does_not_block(tmp_path):
    make_data_seq(tmp_path / "B", {"a": 3, "b": 3})
    gt = tmp_path / "B" / "anno" / "b.txt"
    gt.unlink()
    os.mkfifo(gt)
    try:
        out = _cli(["audit", str(tmp_path / "B")], timeout=60)
    finally:
        try:  # unblock a reader stuck on it (only when the code under test blocked)
            os.close(os.open(gt, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass
    line = _one_error_line(out.stderr)
    assert out.returncode == 2 and f"{gt}: annotation file is a FIFO (named pipe)" in line


@pytest.mark.skipif(not os.path.exists("/dev/zero") or sys.platform != "linux", reason="Linux /dev/zero")
def test_annotation_linking_to_dev_zero_is_refused(tmp_path):
    make_data_seq(tmp_path / "B", {"a": 3})
    gt = tmp_path / "B" / "anno" / "a.txt"
    gt.unlink()
    gt.symlink_to("/dev/zero")
    out = _cli(["audit", str(tmp_path / "B")], timeout=60, memory=3 << 30)  # never all the memory
    line = _one_error_line(out.stderr)
    assert out.returncode == 2 and f"{gt}: annotation file is a character device" in line


def test_infinite_ground_truth_is_an_error_naming_file_and_line(tmp_path, capsys):
    make_data_seq(tmp_path / "B", {"a": 3, "b": 3})
    gt = tmp_path / "B" / "anno" / "b.txt"
    gt.write_text("1,2,3,4\n5,6,inf,8\n1,2,3,4\n")
    assert main(["audit", str(tmp_path / "B")]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"{gt}:2: infinite value" in line
    assert main(["audit", str(tmp_path / "B"), "--skip-bad"]) == 0  # skipped, with a warning naming it
    captured = capsys.readouterr()
    assert f"{gt}:2: infinite value" in captured.err and "| b " not in captured.out


def test_audit_counts_infinite_rows_and_does_not_call_them_ok(tmp_path):
    gt = np.array([[1, 2, 3, 4], [1, 2, np.inf, 4], [np.nan] * 4, [1, 2, 0, 4]], dtype=np.float64)
    seq = TrackSequence("s", [tmp_path / f"{i}.jpg" for i in range(4)], gt)
    audit = audit_benchmark(Benchmark("mem", tmp_path, [seq]), check_images=False)
    row = audit.sequences[0]
    assert (row.nan_rows, row.infinite_rows, row.nonpositive_size) == (1, 1, 1)
    assert not row.clean and "1 infinite row" in row.problems()
    assert "ok" not in audit.table().splitlines()[-2]


def _pysot_json(tmp_path: Path, record: dict) -> Path:
    for i in range(2):
        write_image(tmp_path / "J" / "s" / f"{i:04d}.jpg")
    base = {"img_names": ["s/0000.jpg", "s/0001.jpg"], "gt_rect": [[1, 1, 2, 2], [1, 1, 2, 2]], "attr": []}
    path = tmp_path / "J" / "J.json"
    path.write_text(json.dumps({"s": {**base, **record}}))
    return path


@pytest.mark.parametrize(
    "record, message",
    [
        ({"img_names": 5}, "key 'img_names' must be a list of image paths, got a number"),
        ({"img_names": ["s/0000.jpg", 3]}, "key 'img_names' must be a list of image paths; item 1 is a"),
        ({"attr": 7}, "key 'attr' must be a list of attribute names, got a number"),
        ({"attr": [["IV"]]}, "key 'attr' must be a list of attribute names; item 0 is a list"),
        ({"gt_rect": "x"}, r"key 'gt_rect' must be a list of \[x, y, w, h\], got a string"),
        ({"gt_rect": [[1, 1, 2, 2], {"x": 1}]}, r"key 'gt_rect' must be a list of \[x, y, w, h\]; row 1 is"),
        ({"gt_rect": [[1, 1, 2, 2], [1, 1, "2", 2]]}, r"key 'gt_rect' .*; row 1 is \[1, 1, '2', 2\]"),
        ({"gt_rect": [[1, 1, 2, 2], [1, 1, float("inf"), 2]]}, "gt_rect row 1 holds an infinite value"),
    ],
)
def test_pysot_json_wrong_types_name_file_and_key(tmp_path, record, message):
    path = _pysot_json(tmp_path, record)
    with pytest.raises(DataFormatError, match=rf"J\.json: sequence 's': {message}"):
        load_benchmark(path)


def test_pysot_json_deep_nesting_is_one_line(tmp_path, capsys):
    path = _pysot_json(tmp_path, {})
    path.write_text('{"s": {"img_names": ["s/0000.jpg"], "gt_rect": ' + "[" * 100_000 + "]" * 100_000 + "}}")
    assert main(["audit", str(path)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"{path}: JSON index nested too deeply" in line


def test_a_6mb_bad_line_gives_a_short_error(tmp_path, capsys):
    make_data_seq(tmp_path / "B", {"a": 3})
    gt = tmp_path / "B" / "anno" / "a.txt"
    gt.write_text("1,2,3,4\n" + "7," * 3_000_000 + "\n1,2,3,4\n")
    assert main(["audit", str(tmp_path / "B")]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert len(line) < 400 and f"{gt}:2: expected 4 fields" in line and "(6000000 characters)" in line


def test_import_with_a_6mb_bad_line_gives_a_short_error(tmp_path, capsys):
    make_data_seq(tmp_path / "B", {"a": 3})
    theirs = tmp_path / "theirs" / "B" / "trk"
    theirs.mkdir(parents=True)
    (theirs / "a.txt").write_text("1,2,3,4\n" + "x" * 6_000_000 + "\n")
    rc = main(["import", "--from", "pysot", str(theirs), "--benchmark", str(tmp_path / "B"),
               "--results", str(tmp_path / "res")])  # fmt: skip
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2 and len(line) < 400 and "a.txt:2:" in line


def test_latex_escapes_every_special_character(tmp_path):
    assert latex_escape(r"a$b^c~d{e}f&g%h#i_j\k") == (
        r"a\$b\textasciicircum{}c\textasciitilde{}d\{e\}f\&g\%h\#i\_j\textbackslash{}k"
    )
    assert latex_escape("two\nlines") == "two lines"
    root = tmp_path / "UAVDark135"
    make_data_seq(root, {"a": 4, "b": 4})
    bench = load_benchmark(root)
    name = "trk$^~{x}_1"
    for s in bench:
        write_results(tmp_path / "res", bench.name, name, s.name, s.groundtruth)
    rep = report(tmp_path / "res", bench, out=tmp_path / "out", formats=["latex"], plots=False)
    tex = (tmp_path / "out" / "report.tex").read_text()
    assert rep.files and r"trk\$\textasciicircum{}\textasciitilde{}\{x\}\_1 &" in tex
    assert "trk$" not in tex


def test_conflicting_and_zero_flags_are_errors(tmp_path, capsys):
    pytest.importorskip("nighttrack.trackers")
    make_data_seq(tmp_path / "B", {"a": 3})
    rc = main(["eval", "--tracker", "identity", "--benchmark", str(tmp_path / "B"), "--results",
               str(tmp_path / "res"), "--scheduler", "tcp://127.0.0.1:1", "--no-report"])  # fmt: skip
    line = _one_error_line(capsys.readouterr().err)
    assert rc == 2 and "--scheduler is only used with --executor dask" in line
    assert not (tmp_path / "res").exists()  # refused before any work
    frames = tmp_path / "B" / "data_seq" / "a"
    for flag, value, message in (
        ("--max-frames", "0", "--max-frames: expected an integer >= 1, got 0"),
        ("--fps", "0", "--fps: expected a frame rate > 0 (frames per second), got 0"),
    ):
        rc = main(["track", str(frames), "--init", "1,1,2,2", "--tracker", "identity", flag, value,
                   "--boxes", str(tmp_path / "boxes.txt")])  # fmt: skip
        line = _one_error_line(capsys.readouterr().err)
        assert rc == 2 and message in line


def test_truncated_frame_fails_its_sequence_naming_it_or_warns_under_skip_bad(tmp_path, capsys):
    pytest.importorskip("nighttrack.trackers")
    from tests.commands.bench_fixture import make_benchmark

    bench = make_benchmark(tmp_path, name="B", sequences=2)  # seq0, seq1: 6 frames of 64 x 48
    frame = bench / "data_seq" / "seq1" / "00002.jpg"
    data = frame.read_bytes()
    frame.write_bytes(data[: len(data) * 9 // 10])
    argv = ["eval", "--tracker", "identity", "--benchmark", str(tmp_path / "B"), "--no-report",
            "--workers", "1"]  # fmt: skip
    assert main([*argv, "--results", str(tmp_path / "strict")]) == 1
    out = capsys.readouterr()
    assert f"FAILED seq1: {frame}: truncated JPEG" in out.out
    assert main([*argv, "--results", str(tmp_path / "lenient"), "--skip-bad"]) == 0
    out = capsys.readouterr()
    assert f"{frame}: truncated JPEG" in out.err and "2 run" in out.out
