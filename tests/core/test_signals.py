"""SIGTERM and SIGHUP end ``eval --workers 2`` as Ctrl-C does: workers stopped, finished work kept."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.core.runner_fixtures import render, square_box

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")


def _benchmark(root: Path) -> Path:
    """``a_quick`` (3 frames) and two ``slow`` sequences (200 frames, 10 s each under slow_eval)."""
    import cv2

    bench = root / "sigbench"
    for name, frames in (("a_quick", 3), ("slow1", 200), ("slow2", 200)):
        folder = bench / "data_seq" / name
        folder.mkdir(parents=True)
        for i in range(frames):
            cv2.imwrite(str(folder / f"{i + 1:05d}.jpg"), render(i % 10, 1.0))
        (bench / "anno").mkdir(exist_ok=True)
        lines = [",".join(f"{v:g}" for v in square_box(i % 10, 1.0)) for i in range(frames)]
        (bench / "anno" / f"{name}.txt").write_text("\n".join(lines) + "\n")
    return bench


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


def _alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _wait_for(condition, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def _default_signals() -> None:  # the child must not inherit an ignored SIGHUP (a test run under nohup)
    for number in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, signal.SIG_DFL)


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_signal_stops_both_workers_and_keeps_finished_work(tmp_path, signame):
    pytest.importorskip("nighttrack.trackers")
    bench, results = _benchmark(tmp_path), tmp_path / "res"
    cmd = [sys.executable, "-m", "tests.core.slow_eval", "eval", "--tracker", "identity", "--benchmark",
           str(bench), "--results", str(results), "--workers", "2", "--executor", "process", "--no-report",
           "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals
    )
    workers: list[int] = []
    try:
        quick = results / "sigbench"
        assert _wait_for(lambda: any(quick.glob("*/a_quick.txt")), 120), "the quick sequence never finished"
        assert _wait_for(lambda: len(_children(proc.pid)) >= 2, 30)
        workers[:] = _children(proc.pid)
        assert all(_alive(pid) for pid in workers)
        sent = time.monotonic()
        proc.send_signal(getattr(signal, signame))
        _out, err = proc.communicate(timeout=30)  # orphaned workers would hold the pipes open
        took = time.monotonic() - sent
    finally:
        for pid in [proc.pid, *workers]:  # never leave a process of this test behind
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        proc.communicate()
    number = getattr(signal, signame)
    assert proc.returncode == 128 + number, err
    assert took < 15  # not the 10 s per slow sequence: the workers were stopped, not waited for
    lines = [line for line in err.splitlines() if line.startswith("nighttrack:")]
    assert lines == [f"nighttrack: terminated by {signame}; finished work is kept"], err
    assert "Traceback" not in err
    assert _wait_for(lambda: not any(_alive(pid) for pid in workers), 5), "a worker outlived the parent"
    run = next(quick.iterdir())
    assert (run / "a_quick.txt").read_text().count("\n") == 3  # finished work kept
    assert not (run / "slow1.txt").exists() and not (run / "slow2.txt").exists()
    assert not [p.name for p in run.iterdir() if p.name.endswith(".tmp")]  # no partial file
