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
            times[name].append(_timed(fn, clocks, sync)[1])
    return times


def _timed(
    fn: Callable[[], Any], clocks: tuple[Clock, ...], sync: Callable[[], None] | None
) -> tuple[Any, tuple[float, ...]]:
    if sync:
        sync()
    tics = [clock() for clock in clocks]
    result = fn()
    if sync:
        sync()
    return result, tuple((clock() - tic) * 1000.0 for clock, tic in zip(clocks, tics))


def timed_call(
    fn: Callable[[], Any], clocks: tuple[Clock, ...] = (time.perf_counter,)
) -> tuple[Any, tuple[float, ...]]:
    """One call of ``fn``, timed: ``(its result, milliseconds on each clock)`` (a whole run, a template
    ``init``: calls that happen once; repeated calls go through :func:`interleaved_rounds_ms`)."""
    return _timed(fn, clocks, _sync())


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


def module_times_ms(
    fn: Callable[[], Any],
    modules: Mapping[str, Any],
    repeats: int,
    warmup: int = 1,
    clock: Clock = time.perf_counter,
) -> tuple[float, dict[str, float]]:
    """Where the time of one call of ``fn`` goes: the median milliseconds spent inside each module.

    A forward pre-hook and a forward hook on every module read ``clock`` as the module starts and ends;
    one call of ``fn`` adds up a module's calls (a module run twice in a call counts twice), and the
    medians are over ``repeats`` calls after ``warmup`` untimed ones. Nested modules include their
    children, so the rows do not add up to the whole; the hooks themselves cost a little (a few % on
    small modules), which the whole, timed with the hooks on, includes. On CUDA the device is
    synchronised at each hook once CUDA is in use.

    Args:
        fn: a function of no arguments that calls (some of) the modules.
        modules: name -> a ``torch.nn.Module`` (anything with ``register_forward_pre_hook`` and
            ``register_forward_hook``); the hooks are removed before returning, also on an error.
        repeats: timed calls (at least 1).
        warmup: untimed calls first.
        clock: seconds; e.g. ``time.thread_time`` (this thread's CPU time).

    Returns:
        (median ms of the whole call with the hooks on, name -> median ms inside that module per call;
        0.0 for a module the call never ran).
    """
    sync = _sync()
    starts: dict[str, list[float]] = {name: [] for name in modules}
    spent: dict[str, float] = dict.fromkeys(modules, 0.0)

    def pre(name: str) -> Callable[..., None]:
        def hook(*_: Any) -> None:
            if sync:
                sync()
            starts[name].append(clock())  # a stack: a module may be re-entered within its own call

        return hook

    def post(name: str) -> Callable[..., None]:
        def hook(*_: Any) -> None:
            if sync:
                sync()
            spent[name] += clock() - starts[name].pop()

        return hook

    per_call: dict[str, list[float]] = {name: [] for name in modules}

    def call() -> None:
        for name in spent:
            spent[name] = 0.0
        fn()
        for name, seconds in spent.items():
            per_call[name].append(seconds * 1000.0)

    handles = []
    try:
        for name, module in modules.items():
            handles.append(module.register_forward_pre_hook(pre(name)))
            handles.append(module.register_forward_hook(post(name)))
        rounds = interleaved_rounds_ms({0: call}, repeats, warmup, (clock,))[0]
    finally:
        for handle in handles:
            handle.remove()
    whole = [r[0] for r in rounds]
    per_call = {name: ms[warmup:] for name, ms in per_call.items()}  # the warm-up calls ran it too
    return statistics.median(whole), {name: statistics.median(ms) for name, ms in per_call.items()}


__all__ = [
    "interleaved_clocks_ms",
    "interleaved_ms",
    "interleaved_rounds_ms",
    "median_ms",
    "median_ratio",
    "module_times_ms",
    "timed_call",
]
