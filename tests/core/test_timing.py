"""``nighttrack.timing``: medians after warm-up, calls interleaved round by round (a fake clock)."""

from __future__ import annotations

from nighttrack.timing import interleaved_ms, median_ms


class FakeClock:
    """Seconds that advance only when a timed function says how long it took."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def spend(self, ms: float) -> None:
        self.now += ms / 1000.0


def test_median_ms_skips_the_warmup_and_takes_the_median():
    clock, costs, calls = FakeClock(), iter([500.0, 3.0, 1.0, 2.0, 100.0, 2.0]), []

    def fn():
        calls.append(1)
        clock.spend(next(costs))

    # one warm-up call (500 ms, not counted), then 5 timed: median of 3, 1, 2, 100, 2
    assert abs(median_ms(fn, 5, warmup=1, clock=clock) - 2.0) < 1e-9 and len(calls) == 6


def test_interleaved_ms_calls_each_function_once_per_round():
    clock, order = FakeClock(), []
    fns = {
        "a": lambda: (order.append("a"), clock.spend(1.0)),
        "b": lambda: (order.append("b"), clock.spend(4.0)),
    }
    out = interleaved_ms(fns, 3, warmup=0, clock=clock)
    assert order == ["a", "b"] * 3
    assert abs(out["a"] - 1.0) < 1e-9 and abs(out["b"] - 4.0) < 1e-9
