"""The frame loop: run a tracker over sequences, time it, write pysot results files, resume.

The tracker does the maths (``init``/``track``); this module owns everything around it:

* :func:`run_sequence`: one sequence, frame by frame; frame 0 is the initialisation (its box is the
  ground truth, as pysot writes it); per-frame times cover only the tracker call (frame reading is not
  timed), in seconds.
* :func:`run_benchmark`: every sequence of a benchmark, serially, in worker processes (one torch thread
  each) or on a dask.distributed cluster. Each sequence's results file is written atomically by the parent
  process once the sequence is complete (``nighttrack.benchmarks.write_results``), so an interrupted run
  (crash, Ctrl-C) keeps every finished sequence and leaves no partial file; a rerun skips complete
  sequences unless ``overwrite``. A sequence that fails (e.g. a corrupt frame) is reported in the summary
  and writes nothing; the others go on.
* Results are identical whatever the executor: every sequence runs on a tracker built by the same factory,
  with the same thread count, and with the global random generators seeded from the sequence name.

A *tracker factory* is a picklable callable with no arguments that returns a fresh tracker, e.g. a
:class:`nighttrack.pipeline.RunSpec`. Workers build it once per process and reuse it across sequences
(``init`` resets the tracker's state).
"""

from __future__ import annotations

import logging
import os
import signal
import time
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .checks import check_box
from .errors import InputContractError, NightTrackError
from .types import Sequence, Tracker

log = logging.getLogger(__name__)

Executor = Literal["serial", "process", "dask"]
TrackerFactory = Callable[[], Tracker]

#: How often (in frames) a worker reports progress to the parent's progress bar.
PROGRESS_EVERY = 10


@dataclass
class SequenceOutcome:
    """What running one sequence gave.

    Attributes:
        name: sequence name.
        boxes: N x 4 float64 (x, y, w, h) per frame, pixels, 0-based; ``None`` when it failed.
        times: N float64 seconds per frame (tracker call only); ``None`` when it failed.
        error: one-line message when the sequence failed, else ``None``.
    """

    name: str
    boxes: np.ndarray | None = None
    times: np.ndarray | None = None
    error: str | None = None


@dataclass
class RunSummary:
    """The outcome of :func:`run_benchmark`.

    Attributes:
        run_name: the tracker name in the results layout.
        benchmark: benchmark name.
        results_dir: ``<results_root>/<benchmark>/<run_name>``.
        done: sequences run (and written) now.
        skipped: sequences whose complete results already existed.
        failed: sequence name -> one-line error; nothing was written for them.
        frames: frames tracked now (over ``done``).
        seconds: summed tracker time of ``done`` (s).
        wall_seconds: wall-clock time of the whole run (s).
    """

    run_name: str
    benchmark: str
    results_dir: Path
    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    frames: int = 0
    seconds: float = 0.0
    wall_seconds: float = 0.0

    @property
    def fps(self) -> float:
        """Frames per second of tracker time over the sequences run now (0 when none ran)."""
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def text(self) -> str:
        """A few lines for the CLI: counts, fps and every failure."""
        lines = [
            f"{self.run_name} on {self.benchmark}: {len(self.done)} run, {len(self.skipped)} already done, "
            f"{len(self.failed)} failed; {self.frames} frames at {self.fps:.1f} fps "
            f"({self.wall_seconds:.1f} s wall); results in {self.results_dir}"
        ]
        for name, message in sorted(self.failed.items()):
            lines.append(f"  FAILED {name}: {message}")
        return "\n".join(lines)


def sequence_seed(name: str, seed: int = 0) -> int:
    """A seed for the global random generators derived from the sequence name (order-independent)."""
    return (zlib.crc32(name.encode("utf-8")) + int(seed)) % (2**31)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, NightTrackError):
        return text or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def run_sequence(
    tracker: Tracker,
    sequence: Sequence,
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Track one sequence with OPE: initialise on frame 0's ground truth, track every later frame.

    Args:
        tracker: anything with ``init(frame, box)`` and ``track(frame) -> TrackResult``.
        sequence: the sequence; frames are read lazily (H x W x 3 uint8 BGR).
        progress: called with the number of frames done since its last call (for progress bars).

    Returns:
        ``(boxes, times)``: N x 4 float64 boxes (x, y, w, h, pixels, 0-based; row 0 is the initial box)
        and N float64 seconds per frame (the tracker's ``init``/``track`` call only).

    Raises:
        InputContractError: an empty sequence or an invalid first box.
        DataFormatError / MissingDataError: a frame that cannot be read (names the file).
    """
    n = len(sequence)
    if n == 0:
        raise InputContractError(f"sequence {sequence.name}: no frames")
    gt = np.asarray(sequence.groundtruth, dtype=np.float64)
    if gt.ndim != 2 or gt.shape[1] != 4 or len(gt) == 0:
        raise InputContractError(f"sequence {sequence.name}: ground truth must be N x 4, got {gt.shape}")
    boxes = np.empty((n, 4), dtype=np.float64)
    times = np.empty(n, dtype=np.float64)
    pending = 0
    for i in range(n):
        frame = sequence.frame(i)
        if i == 0:
            init_box = check_box(gt[0], frame.shape, name=f"sequence {sequence.name}: first box")
            tic = time.perf_counter()
            tracker.init(frame, init_box)
            times[0] = time.perf_counter() - tic
            boxes[0] = init_box
        else:
            tic = time.perf_counter()
            result = tracker.track(frame)
            times[i] = time.perf_counter() - tic
            boxes[i] = np.asarray(result.box, dtype=np.float64)
        pending += 1
        if progress is not None and (pending >= PROGRESS_EVERY or i == n - 1):
            progress(pending)
            pending = 0
    return boxes, times


def _run_guarded(
    tracker: Tracker, sequence: Sequence, seed: int, progress: Callable[[int], None] | None = None
) -> SequenceOutcome:
    """Run one sequence with seeded generators; any exception becomes the outcome's error."""
    from .inference import seed_everything

    seed_everything(sequence_seed(sequence.name, seed))
    try:
        boxes, times = run_sequence(tracker, sequence, progress)
    except Exception as exc:  # noqa: BLE001 - one bad sequence must not stop the others
        log.debug("sequence %s failed", sequence.name, exc_info=True)
        return SequenceOutcome(sequence.name, error=_one_line(exc))
    return SequenceOutcome(sequence.name, boxes, times)


# ----------------------------------------------------------------------------------------------------------
# Worker side (process pool and dask): one tracker per process, built on first use.

_WORKER: dict[str, Any] = {}


def _set_threads(threads: int) -> None:
    import torch

    if threads > 0 and torch.get_num_threads() != threads:
        torch.set_num_threads(threads)


def _worker_init(factory: TrackerFactory, threads: int, queue: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and terminates the pool
    _set_threads(threads)
    _WORKER.clear()
    _WORKER.update(factory=factory, tracker=None, queue=queue)


def _worker_task(sequence: Sequence, seed: int) -> SequenceOutcome:
    if _WORKER.get("tracker") is None:
        try:
            _WORKER["tracker"] = _WORKER["factory"]()
        except Exception as exc:  # noqa: BLE001
            return SequenceOutcome(sequence.name, error=f"building the tracker failed: {_one_line(exc)}")
    queue = _WORKER.get("queue")
    progress = (lambda k: queue.put(k)) if queue is not None else None
    return _run_guarded(_WORKER["tracker"], sequence, seed, progress)


def _dask_task(factory: TrackerFactory, key: str, threads: int, sequence: Sequence, seed: int):
    """Run on a dask worker; the tracker is cached per worker process under ``key``."""
    _set_threads(threads)
    cache = _WORKER.setdefault("dask", {})
    if key not in cache:
        try:
            cache[key] = factory()
        except Exception as exc:  # noqa: BLE001
            return SequenceOutcome(sequence.name, error=f"building the tracker failed: {_one_line(exc)}")
    return _run_guarded(cache[key], sequence, seed)


# ----------------------------------------------------------------------------------------------------------
# Parent side.


def _is_complete(path: Path, n_frames: int) -> bool:
    """True when ``path`` is a readable results file with one box per frame."""
    if not path.is_file():
        return False
    from nighttrack.benchmarks import read_results

    try:
        rows = read_results(path)
    except (NightTrackError, OSError, ValueError):
        log.warning("%s: unreadable results file; the sequence is run again", path)
        return False
    if len(rows) != n_frames:
        log.warning("%s: %d rows for %d frames; the sequence is run again", path, len(rows), n_frames)
        return False
    return True


def _iter_serial(factory: TrackerFactory, todo: list[Sequence], threads: int, seed: int, bar):
    import torch

    before = torch.get_num_threads()
    _set_threads(threads)  # the same thread count as a worker: the same numerics
    try:
        try:
            tracker = factory()
        except Exception as exc:  # noqa: BLE001
            message = f"building the tracker failed: {_one_line(exc)}"
            for seq in todo:
                yield SequenceOutcome(seq.name, error=message)
            return
        for seq in todo:
            yield _run_guarded(tracker, seq, seed, bar.update)
    finally:
        _set_threads(before)


def _default_context() -> str:
    import multiprocessing as mp

    return "fork" if "fork" in mp.get_all_start_methods() else "spawn"


def _iter_pool(factory, todo, workers, threads, seed, bar, start_method):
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
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        queue.close()


def _iter_dask(factory, todo, workers, threads, seed, bar, scheduler):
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


MANIFEST_NAME = "manifest.json"
#: Chain-record keys that describe the machine, not the chain (not compared by :func:`write_manifest`):
#: ``precision_record`` (requested / resolved precision and CPU capability, see nighttrack.precision).
MACHINE_KEYS = ("precision_record",)


def software_versions() -> dict[str, str]:
    """Versions of Python and the libraries a run depends on, for manifests."""
    import platform

    import cv2
    import torch

    from . import __version__

    return {
        "nighttrack": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "platform": platform.platform(),
    }


def write_manifest(results_dir: str | os.PathLike, chain: dict[str, Any], overwrite: bool = False) -> Path:
    """Write ``<results_dir>/manifest.json``: the chain (names, weights with sha256, options) and versions.

    An existing manifest describing another chain means the folder holds another run's results: that is an
    error unless ``overwrite`` (which reruns every sequence anyway).

    Raises:
        InputContractError: the folder holds results of a different chain (names both).
    """
    import json

    from .io import atomic_write_json

    path = Path(results_dir) / MANIFEST_NAME
    if path.is_file() and not overwrite:
        try:
            old = json.loads(path.read_text(encoding="utf-8")).get("chain")
        except (OSError, ValueError, AttributeError):
            old = None
        # precision_record names this machine's CPU: the same chain run on another CPU is the same chain
        new = {k: v for k, v in json.loads(json.dumps(chain)).items() if k not in MACHINE_KEYS}
        old = None if old is None else {k: v for k, v in old.items() if k not in MACHINE_KEYS}
        if old is not None and old != new:
            diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            raise InputContractError(
                f"{path}: these results come from another chain (differs in {', '.join(diff)}); "
                "use --name for a new run name or --overwrite to replace them"
            )
    manifest = {
        "chain": chain,
        "software": software_versions(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    return atomic_write_json(path, manifest)


def run_benchmark(
    factory: TrackerFactory,
    sequences: Iterable[Sequence],
    results_root: str | os.PathLike,
    benchmark_name: str,
    run_name: str,
    overwrite: bool = False,
    executor: Executor = "process",
    workers: int = 2,
    threads: int = 1,
    seed: int = 0,
    scheduler: str | None = None,
    start_method: str | None = None,
    progress: bool | None = None,
    on_outcome: Callable[[SequenceOutcome], None] | None = None,
    manifest: dict[str, Any] | None = None,
) -> RunSummary:
    """Run ``factory()``'s tracker over ``sequences`` and write pysot results files.

    Args:
        factory: picklable zero-argument callable returning a fresh tracker (e.g. a ``RunSpec``).
        sequences: the sequences (e.g. ``benchmark.sequences``); names must be unique.
        results_root: results folder; files go to ``<results_root>/<benchmark_name>/<run_name>/``.
        benchmark_name: benchmark name in the layout.
        run_name: tracker name in the layout (e.g. ``siamrpnpp-alex+dce+cgd``).
        overwrite: run every sequence again, even when complete results exist.
        executor: ``"serial"`` (this process), ``"process"`` (a pool of ``workers`` processes; with one
            worker it runs serially) or ``"dask"`` (a dask.distributed cluster: ``scheduler`` address,
            or a LocalCluster of ``workers`` processes when ``None``).
        workers: number of worker processes (``process``, local ``dask``).
        threads: torch threads per worker (and in serial mode); 1 by default.
        seed: base seed; each sequence seeds the global generators with :func:`sequence_seed`.
        scheduler: dask scheduler address (``tcp://host:8786``), only with ``executor="dask"``.
        start_method: multiprocessing start method for ``process`` (default ``fork`` where available).
        progress: show a progress bar over frames (``None``: only on a terminal).
        on_outcome: called in the parent after each sequence (written or failed).
        manifest: the chain's description (JSON-serialisable); written to ``manifest.json`` beside the
            results with software versions, after checking that the folder holds no other chain's results.

    Returns:
        A :class:`RunSummary`. A failed sequence leaves no results file.

    Raises:
        InputContractError: an unknown executor, ``workers < 1`` or duplicate sequence names.
        KeyboardInterrupt: passed on after the workers are stopped; finished sequences are kept.
    """
    from tqdm import tqdm

    from nighttrack.benchmarks import result_path, write_results

    if executor not in ("serial", "process", "dask"):
        raise InputContractError(f"executor: expected serial, process or dask, got {executor!r}")
    if workers < 1:
        raise InputContractError(f"workers: expected >= 1, got {workers}")
    sequences = list(sequences)
    names = [s.name for s in sequences]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise InputContractError(f"duplicate sequence names: {', '.join(dup)}")
    results_root = Path(results_root)
    summary = RunSummary(run_name, benchmark_name, results_root / benchmark_name / run_name)
    start = time.perf_counter()
    if manifest is not None:
        write_manifest(summary.results_dir, manifest, overwrite=overwrite)

    todo: list[Sequence] = []
    for seq in sequences:
        path = result_path(results_root, benchmark_name, run_name, seq.name)
        if not overwrite and _is_complete(Path(path), len(seq)):
            summary.skipped.append(seq.name)
        else:
            todo.append(seq)
    if summary.skipped:
        log.info("%s: %d sequences already complete (skipped)", run_name, len(summary.skipped))
    if not todo:
        summary.wall_seconds = time.perf_counter() - start
        return summary

    total = sum(len(s) for s in todo)
    bar = tqdm(total=total, unit="frame", desc=run_name, disable=None if progress is None else not progress)
    seq_count = 0
    outcomes = None
    try:
        if executor == "dask":
            outcomes = _iter_dask(factory, todo, workers, threads, seed, bar, scheduler)
        elif executor == "process" and workers > 1 and len(todo) > 1:
            outcomes = _iter_pool(factory, todo, min(workers, len(todo)), threads, seed, bar, start_method)
        else:
            outcomes = _iter_serial(factory, todo, threads, seed, bar)
        for outcome in outcomes:
            seq_count += 1
            if outcome.error is not None:
                summary.failed[outcome.name] = outcome.error
                log.error("sequence %s failed: %s", outcome.name, outcome.error)
            else:
                write_results(
                    results_root, benchmark_name, run_name, outcome.name, outcome.boxes, outcome.times
                )
                summary.done.append(outcome.name)
                summary.frames += len(outcome.boxes)
                summary.seconds += float(outcome.times.sum())
            bar.set_postfix_str(
                f"seq {seq_count}/{len(todo)}" + (f", {summary.fps:.1f} fps" if summary.seconds > 0 else "")
            )
            if on_outcome is not None:
                on_outcome(outcome)
    finally:
        if outcomes is not None:
            outcomes.close()  # stops the workers now when the loop ends early (error or Ctrl-C)
        bar.close()
        summary.wall_seconds = time.perf_counter() - start
    return summary
