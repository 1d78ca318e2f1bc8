"""``nighttrack bench --part allocator``: both allocator settings are measured, each in its own child
process (the kept one with the allocator changed, the default one untouched), and the ratios are
positive."""

from __future__ import annotations

import pytest

from nighttrack.allocator import _glibc
from nighttrack.commands.bench_parts import allocator, run_part

pytestmark = pytest.mark.skipif(_glibc() is None, reason="glibc's allocator settings only")


def test_both_settings_are_measured_in_children_and_the_ratios_are_positive(capsys):
    result = run_part("allocator", allocator.SMOKE)  # one child of each setting, in-memory frames
    text = capsys.readouterr().out
    assert [len(result["children"][s]) for s in allocator.SETTINGS] == [1, 1]
    assert all(not r["kept"] for r in result["children"]["default"])
    assert all(r["kept"] for r in result["children"]["kept"])
    for name in allocator.PARTS:
        row = result["parts"][name]
        assert row["default_cpu_ms"] > 0 and row["kept_cpu_ms"] > 0 and row["ratio_default_kept"] > 0
        assert row["default_faults"] >= 0 and row["kept_faults"] >= 0
    assert all(r > 0 for r in result["chain_over_tracker"].values())
    assert "default / kept" in text and result["frames"] == 3


def test_a_failing_child_is_one_line():
    from nighttrack.errors import NightTrackError

    # a real child process that fails at once: its options lack the frame count and the chain
    with pytest.raises(NightTrackError, match="the default child failed: TypeError: .*missing"):
        allocator.run_child({"setting": "default"})
