"""The one timing helper of the speed benchmarks (``nighttrack bench`` and ``scripts/bench_*.py``).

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


def interleaved_ms(
    fns: Mapping[str, Callable[[], Any]], repeats: int, warmup: int = 1, clock: Clock = time.perf_counter
) -> dict[str, float]:
    """Median milliseconds per call of each function, the calls interleaved (one round calls each once).

    Args:
        fns: name -> a function of no arguments.
        repeats: timed rounds (at least 1).
        warmup: untimed calls of each function first (compilation, caches, allocator).
        clock: seconds; ``time.perf_counter`` (wall, default) or ``time.thread_time`` (this thread's CPU).
    """
    sync = _sync()
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(max(1, repeats)):
        for name, fn in fns.items():
            if sync:
                sync()
            tic = clock()
            fn()
            if sync:
                sync()
            times[name].append((clock() - tic) * 1000.0)
    return {name: statistics.median(t) for name, t in times.items()}


def median_ms(
    fn: Callable[[], Any], repeats: int, warmup: int = 1, clock: Clock = time.perf_counter
) -> float:
    """Median milliseconds of ``fn()`` over ``repeats`` calls after ``warmup`` untimed calls."""
    return interleaved_ms({"fn": fn}, repeats, warmup, clock)["fn"]


__all__ = ["interleaved_ms", "median_ms"]
