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


class FakeModule:
    """A module-like object: calling it runs its forward pre-hooks, its body, its forward hooks."""

    def __init__(self, body):
        self.body, self.pre, self.post = body, {}, {}

    def register_forward_pre_hook(self, hook):
        return self._register(self.pre, hook)

    def register_forward_hook(self, hook):
        return self._register(self.post, hook)

    def _register(self, table, hook):
        key = object()
        table[key] = hook

        class Handle:
            def remove(_self):
                del table[key]

        return Handle()

    def __call__(self):
        for hook in list(self.pre.values()):
            hook(self, ())
        self.body()
        for hook in list(self.post.values()):
            hook(self, (), None)


def test_module_times_sum_a_modules_calls_nest_children_and_take_medians():
    from nighttrack.timing import module_times_ms

    clock = FakeClock()
    leaf_costs = iter([9.0, 9.0, 1.0, 1.0, 3.0, 3.0, 2.0, 2.0])  # two leaf calls per outer call
    leaf = FakeModule(lambda: clock.spend(next(leaf_costs)))
    idle = FakeModule(lambda: None)

    def outer_body():
        clock.spend(0.5)
        leaf()
        leaf()

    outer = FakeModule(outer_body)

    def fn():
        outer()
        clock.spend(0.25)  # outside every module: only the whole sees it

    whole, per = module_times_ms(fn, {"outer": outer, "outer.leaf": leaf, "idle": idle}, 3, 1, clock)
    # the warm-up call (leaf 9 + 9) is not counted; per call the leaf sums its two calls: 2, 6, 4
    assert abs(per["outer.leaf"] - 4.0) < 1e-9
    assert abs(per["outer"] - 4.5) < 1e-9 and abs(whole - 4.75) < 1e-9
    assert per["idle"] == 0.0
    assert not outer.pre and not outer.post and not leaf.pre and not leaf.post, "hooks removed"


def test_timed_call_returns_the_result_and_one_time_per_clock():
    from nighttrack.timing import timed_call

    wall, cpu = FakeClock(), FakeClock()

    def fn():
        wall.spend(5.0)
        cpu.spend(2.0)
        return "done"

    result, (w, c) = timed_call(fn, (wall, cpu))
    assert result == "done" and abs(w - 5.0) < 1e-9 and abs(c - 2.0) < 1e-9
