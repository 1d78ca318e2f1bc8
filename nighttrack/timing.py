"""The one timing helper of the speed benchmarks (``nighttrack bench`` and its ``--part`` measurements).

Speeds are medians of several timed calls after warm-up calls, never a single call; ratios are taken
between functions timed in the same process, interleaved round by round (:func:`interleaved_ms`) so
that load drifting on a shared machine affects both sides alike. On CUDA the device is synchronised
around each call once CUDA is in use, so the time is the work's, not the launch's.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable, Mapping
from typing import Any

Clock = Callable[[], float]


def _sync() -> Callable[[], None] | None:
    torch = sys.modules.get("torch")  # CUDA can only be in use when torch was imported
    if torch is not None and torch.cuda.is_available() and torch.cuda.is_initialized():
        return torch.cuda.synchronize
    return None


def interleaved_rounds_ms(
    fns: Mapping[Any, Callable[[], Any]],
    repeats: int,
    warmup: int = 1,
    clocks: tuple[Clock, ...] = (time.perf_counter,),
) -> dict[Any, list[tuple[float, ...]]]:
    """Milliseconds of every timed call of each function on each clock, the calls interleaved.

    One round calls each function once, in turn, so that a load drifting on a shared machine hits them
    all alike (timed one block after the other, the parts of a chain can add up to more, or less, than
    the chain). Every clock reads the same calls: ``(time.perf_counter, time.process_time)`` gives the
    wall and the process CPU time of each call. Round ``i`` of two functions is a pair: the median of
    the per-round ratios is robust to a load that changes between rounds.

    Args:
        fns: name -> a function of no arguments.
        repeats: timed rounds (at least 1).
        warmup: untimed calls of each function first (compilation, caches, allocator).
        clocks: seconds; e.g. ``time.perf_counter`` (wall), ``time.thread_time`` (this thread's CPU).

    Returns:
        name -> one tuple per round, one value per clock in the order of ``clocks``.
    """
    sync = _sync()
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[Any, list[tuple[float, ...]]] = {name: [] for name in fns}
    for _ in range(max(1, repeats)):
        for name, fn in fns.items():
            if sync:
                sync()
            tics = [clock() for clock in clocks]
            fn()
            if sync:
                sync()
            times[name].append(tuple((clock() - tic) * 1000.0 for clock, tic in zip(clocks, tics)))
    return times


def interleaved_clocks_ms(
    fns: Mapping[Any, Callable[[], Any]],
    repeats: int,
    warmup: int = 1,
    clocks: tuple[Clock, ...] = (time.perf_counter,),
) -> dict[Any, tuple[float, ...]]:
    """Median milliseconds per call of each function on each clock, the calls interleaved
    (:func:`interleaved_rounds_ms`): name -> one median per clock, in the order of ``clocks``."""
    rounds = interleaved_rounds_ms(fns, repeats, warmup, clocks)
    return {name: tuple(statistics.median(col) for col in zip(*rs)) for name, rs in rounds.items()}


def median_ratio(
    reference: list[tuple[float, ...]], candidate: list[tuple[float, ...]], clock: int = 0
) -> float:
    """The median over rounds of reference / candidate time (> 1: the candidate is faster), from two
    functions' rounds of :func:`interleaved_rounds_ms`, on clock number ``clock``."""
    return statistics.median(r[clock] / max(c[clock], 1e-9) for r, c in zip(reference, candidate))


def interleaved_ms(
    fns: Mapping[str, Callable[[], Any]], repeats: int, warmup: int = 1, clock: Clock = time.perf_counter
) -> dict[str, float]:
    """Median milliseconds per call of each function on one clock, the calls interleaved
    (:func:`interleaved_clocks_ms`)."""
    return {name: ms[0] for name, ms in interleaved_clocks_ms(fns, repeats, warmup, (clock,)).items()}


def median_ms(
    fn: Callable[[], Any], repeats: int, warmup: int = 1, clock: Clock = time.perf_counter
) -> float:
    """Median milliseconds of ``fn()`` over ``repeats`` calls after ``warmup`` untimed calls."""
    return interleaved_ms({"fn": fn}, repeats, warmup, clock)["fn"]


__all__ = ["interleaved_clocks_ms", "interleaved_ms", "median_ms"]
