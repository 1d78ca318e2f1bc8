"""``nighttrack.executors.fork_map``: the results in the order of the jobs, in this process for one
worker or one job, else in a forked pool of at most one process per job."""

from __future__ import annotations

import multiprocessing
import os

import pytest

from nighttrack.executors import fork_map, pool_worker_signals


def _square_and_pid(k: int) -> tuple[int, int]:
    return k * k, os.getpid()


def test_serial_path_runs_in_this_process_and_keeps_the_order(monkeypatch):
    def no_pool(*args, **kwargs):
        raise AssertionError("a pool was started")

    monkeypatch.setattr(multiprocessing, "get_context", no_pool)
    for workers, jobs in ((1, [3, 1, 2]), (0, [5, 4]), (4, [7])):
        out = fork_map(_square_and_pid, jobs, workers)
        assert [v for v, _ in out] == [k * k for k in jobs]
        assert {pid for _, pid in out} == {os.getpid()}
    assert fork_map(_square_and_pid, [], 4) == []


def test_pool_path_forks_at_most_one_worker_per_job_with_the_pool_signals(monkeypatch):
    seen = {}
    real = multiprocessing.get_context

    class Recording:
        def __init__(self, method):
            seen["method"] = method
            self.ctx = real(method)

        def Pool(self, processes, initializer=None, **kwargs):  # noqa: N802 (multiprocessing's name)
            seen.update(processes=processes, initializer=initializer)
            return self.ctx.Pool(processes, initializer=initializer, **kwargs)

    monkeypatch.setattr(multiprocessing, "get_context", Recording)
    jobs = [9, 2, 7, 4, 1, 8]
    out = fork_map(_square_and_pid, jobs, workers=2)
    assert [v for v, _ in out] == [k * k for k in jobs]
    assert os.getpid() not in {pid for _, pid in out}
    assert seen == {"method": "fork", "processes": 2, "initializer": pool_worker_signals}
    fork_map(_square_and_pid, [1, 2], workers=8)
    assert seen["processes"] == 2


@pytest.mark.parametrize("chunksize", [1, 3])
def test_chunksize_keeps_the_order(chunksize):
    jobs = list(range(10, 0, -1))
    assert [v for v, _ in fork_map(_square_and_pid, jobs, 3, chunksize)] == [k * k for k in jobs]
