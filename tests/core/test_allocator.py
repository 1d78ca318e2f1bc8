"""``nighttrack.allocator``: glibc keeps freed memory in the process (its effect on speed is measured by
``nighttrack bench --part allocator``, not here)."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from nighttrack import allocator


class FakeLibc:
    def __init__(self, accept: bool = True):
        self.calls: list[tuple[int, int]] = []
        self.accept = accept

    def mallopt(self, param: int, value: int) -> int:
        self.calls.append((param, value))
        return 1 if self.accept else 0


@pytest.fixture
def fake(monkeypatch):
    libc = FakeLibc()
    monkeypatch.setattr(allocator, "_glibc", lambda: libc)
    monkeypatch.setitem(allocator._ALLOCATOR, "kept", False)
    monkeypatch.delenv("NIGHTTRACK_KEEP_FREED_MEMORY", raising=False)
    return libc


def test_it_sets_glibcs_trim_pad_and_mmap_thresholds_once(fake):
    assert allocator.keep_freed_memory() is True
    # M_TRIM_THRESHOLD -1, M_TOP_PAD -2, M_MMAP_THRESHOLD -3 (malloc.h)
    assert dict(fake.calls) == {-1: 2**31 - 1, -2: 64 << 20, -3: 32 << 20}
    assert allocator.keep_freed_memory() is True and len(fake.calls) == 3  # once per process


def test_a_refused_option_is_reported(fake):
    fake.accept = False
    assert allocator.keep_freed_memory() is False


def test_the_environment_variable_leaves_the_allocator_alone(fake, monkeypatch):
    monkeypatch.setenv("NIGHTTRACK_KEEP_FREED_MEMORY", "0")
    assert allocator.keep_freed_memory() is False and fake.calls == []


def test_every_command_sets_it_first(fake, tmp_path, capsys):
    from nighttrack.cli import main

    assert main(["audit", str(tmp_path / "missing")]) == 2  # a one-line error, after the setting
    assert len(fake.calls) == 3 and "missing" in capsys.readouterr().err


@pytest.mark.skipif(allocator._glibc() is None, reason="the setting is glibc's")
def test_glibc_accepts_the_values():
    code = "from nighttrack.allocator import keep_freed_memory; print(keep_freed_memory())"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "True"


def test_a_pool_worker_sets_it_and_a_library_caller_keeps_its_own(fake):
    from nighttrack import executors

    executors.set_threads(1)  # the serial executor runs in the caller's process: left alone
    assert fake.calls == []
    handler = signal.getsignal(signal.SIGINT)
    try:
        executors._worker_init(lambda: None, 1, None)  # a pool worker's initializer
    finally:
        signal.signal(signal.SIGINT, handler)
        executors._WORKER.clear()
    assert len(fake.calls) == 3
