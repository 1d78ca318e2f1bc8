"""Run a tracker over a benchmark's sequences: results files, resume, manifest, failures.

The tracker does the maths (``init``/``track``); the kernel owns everything around it, in four modules:
:mod:`nighttrack.loop` (one sequence, frame by frame, timed), :mod:`nighttrack.executors` (serial,
process pool, dask), :mod:`nighttrack.manifest` (the run's record) and this one, which ties them:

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
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputContractError, NightTrackError
from .executors import Executor, TrackerFactory, iter_dask, iter_pool, iter_serial
from .loop import SequenceOutcome
from .manifest import mark_rewritten, stale_sequences, write_manifest
from .paths import check_name
from .types import TrackSequence

log = logging.getLogger(__name__)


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

    @property
    def throughput(self) -> float:
        """Frames per wall-clock second of the whole run, all workers together (0 when none ran)."""
        return self.frames / self.wall_seconds if self.frames and self.wall_seconds > 0 else 0.0

    def text(self) -> str:
        """A few lines for the CLI: counts, throughput and per-worker fps, and every failure."""
        speed = (
            f"; {self.frames} frames in {self.wall_seconds:.1f} s wall: {self.throughput:.1f} fps throughput "
            f"(frames / wall s), {self.fps:.1f} fps per worker (frames / tracker s)"
            if self.frames
            else ""
        )
        lines = [
            f"{self.run_name} on {self.benchmark}: {len(self.done)} run, {len(self.skipped)} already done, "
            f"{len(self.failed)} failed{speed}; results in {self.results_dir}"
        ]
        for name, message in sorted(self.failed.items()):
            lines.append(f"  FAILED {name}: {message}")
        return "\n".join(lines)


def _is_complete(path: Path, n_frames: int) -> bool:
    """True when ``path`` is a readable results file with one box per frame."""
    if not path.is_file():
        return False
    from .results import read_results

    try:
        rows = read_results(path)
    except (NightTrackError, OSError, ValueError):
        log.warning("%s: unreadable results file; the sequence is run again", path)
        return False
    if len(rows) != n_frames:
        log.warning("%s: %d rows for %d frames; the sequence is run again", path, len(rows), n_frames)
        return False
    return True


def run_benchmark(
    factory: TrackerFactory,
    sequences: Iterable[TrackSequence],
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
        InputContractError: an unknown executor, ``workers < 1``, duplicate sequence names, or a run or
            benchmark name that is not one file name (:func:`nighttrack.paths.check_name`). A sequence
            whose name is not one file name is reported as failed; the others run.
        KeyboardInterrupt: passed on after the workers are stopped; finished sequences are kept.
    """
    from tqdm import tqdm

    from .results import result_path, write_results

    if executor not in ("serial", "process", "dask"):
        raise InputContractError(f"executor: expected serial, process or dask, got {executor!r}")
    if workers < 1:
        raise InputContractError(f"workers: expected >= 1, got {workers}")
    sequences = list(sequences)
    names = [s.name for s in sequences]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise InputContractError(f"duplicate sequence names: {', '.join(dup)}")
    check_name(benchmark_name, "benchmark name")
    check_name(run_name, "run name (--name)")
    results_root = Path(results_root)
    summary = RunSummary(run_name, benchmark_name, results_root / benchmark_name / run_name)
    start = time.perf_counter()
    refused: dict[str, str] = {}  # sequence name -> check_name's one-line message
    for name in names:
        try:
            check_name(name, "sequence name")
        except InputContractError as exc:
            refused[name] = str(exc)
    stale: set[str] = set()
    if manifest is not None:
        valid = [n for n in names if n not in refused]
        write_manifest(summary.results_dir, manifest, overwrite=overwrite, rerun=valid)
        stale = stale_sequences(summary.results_dir)

    todo: list[TrackSequence] = []
    for seq in sequences:
        if seq.name in refused:
            summary.failed[seq.name] = refused[seq.name]
            log.error("skipped: %s", refused[seq.name])
            continue
        path = result_path(results_root, benchmark_name, run_name, seq.name)
        if not overwrite and seq.name not in stale and _is_complete(Path(path), len(seq)):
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
            outcomes = iter_dask(factory, todo, workers, threads, seed, bar, scheduler)
        elif executor == "process" and workers > 1 and len(todo) > 1:
            outcomes = iter_pool(factory, todo, min(workers, len(todo)), threads, seed, bar, start_method)
        else:
            outcomes = iter_serial(factory, todo, threads, seed, bar)
        for outcome in outcomes:
            seq_count += 1
            if outcome.error is not None:
                summary.failed[outcome.name] = outcome.error
                log.error("sequence %s failed: %s", outcome.name, outcome.error)
            else:
                write_results(
                    results_root, benchmark_name, run_name, outcome.name, outcome.boxes, outcome.times
                )
                if outcome.name in stale:
                    mark_rewritten(summary.results_dir, outcome.name)
                    stale.discard(outcome.name)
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
