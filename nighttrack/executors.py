"""The executors of :func:`nighttrack.runner.run_benchmark`: serial, a process pool, dask.distributed.

Each yields one :class:`~nighttrack.loop.SequenceOutcome` per sequence, in completion order. Workers
build the tracker once per process from the picklable factory, with the same torch thread count as the
serial executor, so the numbers are the same whatever runs them.
"""

from __future__ import annotations

import signal
from collections.abc import Callable
from typing import Any, Literal

from .allocator import keep_freed_memory
from .errors import InputContractError, NightTrackError
from .loop import SequenceOutcome, one_line, run_guarded
from .types import Tracker, TrackSequence

Executor = Literal["serial", "process", "dask"]
TrackerFactory = Callable[[], Tracker]

# Worker side (process pool and dask): one tracker per process, built on first use.

_WORKER: dict[str, Any] = {}


def set_threads(threads: int) -> None:
    """Use ``threads`` CPU threads in this process: torch's and OpenCV's (the correlation-filter trackers
    and the frame resizes run in OpenCV). ``threads <= 0`` leaves both as they are."""
    import cv2
    import torch

    if threads > 0 and torch.get_num_threads() != threads:
        torch.set_num_threads(threads)
    if threads > 0 and cv2.getNumThreads() != threads:
        cv2.setNumThreads(threads)


def pool_worker_signals() -> None:
    """A pool worker's signals (its ``initializer``): Ctrl-C ignored, the parent handles it and terminates
    the pool; SIGTERM and SIGHUP back to their default action, so that ``terminate()`` ends the worker
    quietly instead of raising in it the handler a forked worker inherits from the command (an ignored
    signal, nohup's, stays ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):
        number = getattr(signal, name, None)
        if number is not None and callable(signal.getsignal(number)):
            signal.signal(number, signal.SIG_DFL)


def fork_map(fn: Callable[[Any], Any], jobs: list, workers: int, chunksize: int = 1) -> list:
    """``[fn(job) for job in jobs]``, in the order of ``jobs``: in this process when ``workers <= 1`` or
    fewer than two jobs, else in a forked pool of ``min(workers, len(jobs))`` processes started with
    :func:`pool_worker_signals`. ``fn`` is a module-level function; jobs and results are pickled."""
    import multiprocessing  # the module attribute, looked up per call

    jobs = list(jobs)
    if workers <= 1 or len(jobs) < 2:
        return [fn(job) for job in jobs]
    processes = min(workers, len(jobs))
    with multiprocessing.get_context("fork").Pool(processes, initializer=pool_worker_signals) as pool:
        return pool.map(fn, jobs, chunksize=chunksize)


def _worker_init(factory: TrackerFactory, threads: int, queue: Any) -> None:
    pool_worker_signals()
    keep_freed_memory()  # a spawned worker does not inherit the parent's allocator setting
    set_threads(threads)
    _WORKER.clear()
    _WORKER.update(factory=factory, tracker=None, queue=queue)


def _worker_task(sequence: TrackSequence, seed: int) -> SequenceOutcome:
    if _WORKER.get("tracker") is None:
        try:
            _WORKER["tracker"] = _WORKER["factory"]()
        except Exception as exc:  # noqa: BLE001
            return SequenceOutcome(sequence.name, error=f"building the tracker failed: {one_line(exc)}")
    queue = _WORKER.get("queue")
    progress = (lambda k: queue.put(k)) if queue is not None else None
    return run_guarded(_WORKER["tracker"], sequence, seed, progress)


def _dask_task(factory: TrackerFactory, key: str, threads: int, sequence: TrackSequence, seed: int):
    """Run on a dask worker; the tracker is cached per worker process under ``key``."""
    keep_freed_memory()
    set_threads(threads)
    cache = _WORKER.setdefault("dask", {})
    if key not in cache:
        try:
            cache[key] = factory()
        except Exception as exc:  # noqa: BLE001
            return SequenceOutcome(sequence.name, error=f"building the tracker failed: {one_line(exc)}")
    return run_guarded(cache[key], sequence, seed)


# Parent side.


def iter_serial(factory: TrackerFactory, todo: list[TrackSequence], threads: int, seed: int, bar):
    import cv2
    import torch

    before, before_cv = torch.get_num_threads(), cv2.getNumThreads()
    set_threads(threads)  # the same thread count as a worker: the same numerics
    try:
        try:
            tracker = factory()
        except Exception as exc:  # noqa: BLE001
            message = f"building the tracker failed: {one_line(exc)}"
            for seq in todo:
                yield SequenceOutcome(seq.name, error=message)
            return
        for seq in todo:
            yield run_guarded(tracker, seq, seed, bar.update)
    finally:
        torch.set_num_threads(before)
        cv2.setNumThreads(before_cv)


def _default_context() -> str:
    import multiprocessing as mp

    return "fork" if "fork" in mp.get_all_start_methods() else "spawn"


def iter_pool(factory, todo, workers, threads, seed, bar, start_method):
    import concurrent.futures as cf
    import multiprocessing as mp
    import queue as queue_mod

    ctx = mp.get_context(start_method or _default_context())
    queue = ctx.Queue()
    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(factory, threads, queue)
    )

    def drain() -> None:
        while True:
            try:
                bar.update(queue.get_nowait())
            except queue_mod.Empty:
                return

    try:
        pending = {pool.submit(_worker_task, seq, seed): seq.name for seq in todo}
        while pending:
            finished, _ = cf.wait(pending, timeout=0.2, return_when=cf.FIRST_COMPLETED)
            drain()
            for future in finished:
                name = pending.pop(future)
                try:
                    yield future.result()
                except cf.process.BrokenProcessPool as exc:
                    raise NightTrackError(f"a worker process died while running {name} ({exc})") from exc
        drain()
        pool.shutdown(wait=True)
    except BaseException:
        processes = list(getattr(pool, "_processes", {}).values())
        for proc in processes:
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        _reap(processes)
        raise
    finally:
        queue.close()


def _reap(processes: list, timeout: float = 5.0) -> None:
    """Wait for terminated workers (no zombie, no orphan outlives the parent); kill any that linger."""
    import time

    deadline = time.monotonic() + timeout
    for proc in processes:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            try:
                proc.kill()
                proc.join(1.0)
            except OSError:  # already reaped by the pool's own thread
                pass


def iter_dask(factory, todo, workers, threads, seed, bar, scheduler):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise InputContractError(
            "executor 'dask' needs dask.distributed: pip install 'nighttrack[dask]'"
        ) from exc
    import uuid

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout="20s")
    else:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
        client = Client(cluster)
    key = uuid.uuid4().hex
    try:
        remote_factory = client.scatter(factory, broadcast=True)
        futures = [
            client.submit(
                _dask_task, remote_factory, key, threads, seq, seed, key=f"{seq.name}-{key}", pure=False
            )
            for seq in todo
        ]
        for future in as_completed(futures):
            outcome = future.result()
            if outcome.boxes is not None:
                bar.update(len(outcome.boxes))
            yield outcome
    except BaseException:
        client.cancel(futures if "futures" in locals() else [])
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
