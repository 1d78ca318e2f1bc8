"""``nighttrack.timing``: medians after warm-up, calls interleaved round by round (a fake clock)."""

from __future__ import annotations

from nighttrack.timing import interleaved_ms, interleaved_rounds_ms, median_ms, median_ratio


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


def test_interleaved_rounds_pair_the_calls_and_median_ratio_reads_them():
    clock = FakeClock()
    costs = {"ref": iter([4.0, 40.0, 6.0]), "new": iter([2.0, 10.0, 2.0])}
    fns = {name: (lambda it=it: clock.spend(next(it))) for name, it in costs.items()}
    rounds = interleaved_rounds_ms(fns, 3, warmup=0, clocks=(clock, clock))
    assert [round(r[0], 6) for r in rounds["ref"]] == [4.0, 40.0, 6.0] and len(rounds["ref"][1]) == 2
    # per-round ratios 2, 4, 3: median 3 (the ratio of the medians would be 6 / 2 = 3 too, but not in general)
    assert abs(median_ratio(rounds["ref"], rounds["new"]) - 3.0) < 1e-9
