"""``nighttrack bench --part cgd-cpu``: the per-module profile reports the whole and its modules, nested
modules inside their parents, and the candidates are timed against ``ref``."""

from __future__ import annotations

import pytest

from nighttrack.commands.bench_parts import run_part
from nighttrack.errors import InputContractError, UnknownNameError


def test_profile_reports_the_whole_and_each_module_and_ref_is_the_reference(capsys):
    result = run_part("cgd-cpu", ["--size", "40", "--profile", "--only", "eighth", "--repeats", "3"])
    text = capsys.readouterr().out
    profile = result["profile"]
    modules = profile["modules"]
    assert profile["whole_ms"] > 0 and "(whole stage, hooks on)" in text
    assert modules and all(ms >= 0.0 for ms in modules.values())
    # a parent includes its children; no module takes longer than the whole call (tiny slack: clock reads)
    for name, ms in modules.items():
        parent = name.rsplit(".", 1)[0]
        if "." in name and parent in modules:
            assert modules[parent] + 1e-6 >= ms, name
        assert ms <= profile["whole_ms"] + 1e-6, name
    assert sum(ms for n, ms in modules.items() if "." not in n) > 0
    rows = {row["name"]: row for row in result["candidates"]}
    assert set(rows) == {"ref", "eighth"} and rows["ref"]["speedup"] == 1.0
    assert rows["eighth"]["ms"] > 0 and rows["eighth"]["params"] == rows["ref"]["params"]
    assert result["clock"] == "CPU time of this thread"


def test_unknown_candidate_and_more_threads_are_one_line():
    with pytest.raises(UnknownNameError, match="did you mean 'eighth'"):
        run_part("cgd-cpu", ["--only", "eigth"])
    with pytest.raises(InputContractError, match="--threads must be 1"):
        run_part("cgd-cpu", ["--threads", "2"])
