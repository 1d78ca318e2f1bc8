"""The SynthDark generators' process pools end quietly: each worker starts with
``nighttrack.executors.pool_worker_signals``, so the command's SIGTERM handler, which a forked worker
inherits, does not raise a traceback in it when the pool terminates."""

from __future__ import annotations

import multiprocessing
import signal

import pytest
from nighttrack.synthdark import generate as gen
from nighttrack.synthdark import pairs

from nighttrack.executors import pool_worker_signals


class FakeContext:
    """``multiprocessing.get_context(...)`` whose pool records its initializer and maps in this process."""

    def __init__(self):
        self.initializers = []

    def Pool(self, processes, initializer=None, *args, **kwargs):  # noqa: N802 (multiprocessing's name)
        self.initializers.append(initializer)
        return self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, fn, jobs, chunksize=None):
        return [fn(job) for job in jobs]


@pytest.fixture
def context(monkeypatch):
    fake = FakeContext()
    monkeypatch.setattr(multiprocessing, "get_context", lambda method=None: fake)
    return fake


def test_every_generator_pool_starts_its_workers_with_the_pool_signals(tmp_path, context):
    bench = gen.generate_benchmark(tmp_path / "b", sequences=2, frames=2, size=(64, 48), workers=2)
    gen.write_clean_copy(bench, workers=2)
    pairs.generate_pairs(tmp_path / "p", count=2, size=32, workers=2)
    assert context.initializers == [pool_worker_signals] * 3


def test_pool_worker_signals_restores_the_default_termination_and_ignores_ctrl_c():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        signal.signal(signal.SIGTERM, lambda *a: None)  # as the command's handler, inherited by a fork
        pool_worker_signals()
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)
