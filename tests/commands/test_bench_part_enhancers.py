"""``bench --part enhancers``: one row per enhancer and crop, ratios against the named reference, the
fp32/bf16 difference of the identity is zero; a reference that is not timed is a one-line error."""

from __future__ import annotations

import pytest

from nighttrack.cli import main
from nighttrack.commands.bench_parts import run_part

pytest.importorskip("nighttrack.enhancers")


def test_enhancers_part_rows_and_ratios(capsys):
    argv = ["--enhancers", "none,gamma,dce", "--sizes", "16,24", "--reference", "gamma", "--repeats", "3"]
    result = run_part("enhancers", [*argv, "--warmup", "1"])
    text = capsys.readouterr().out
    rows = {(r["enhancer"], r["crop"]): r for r in result["rows"]}
    assert set(rows) == {(e, s) for e in ("none", "gamma", "dce") for s in (16, 24)}
    for r in rows.values():
        assert r["fp32_ms"] > 0 and r["bf16_ms"] > 0
        assert r["bf16_over_fp32"] == pytest.approx(r["bf16_ms"] / r["fp32_ms"])
        assert r["fp32_over_reference"] > 0 and r["max_abs_diff"] >= r["mean_abs_diff"] >= 0
    assert (
        rows[("gamma", 16)]["fp32_over_reference"] == 1.0
        and rows[("gamma", 24)]["fp32_over_reference"] == 1.0
    )
    assert rows[("none", 16)]["max_abs_diff"] == 0.0  # the identity has nothing to round
    assert rows[("dce", 24)]["max_abs_diff"] > 0  # bf16 autocast really runs the network in bf16
    assert "| fp32 / gamma |" in text and "| dce | 24 |" in text


def test_enhancers_part_misuse_is_one_line(capsys):
    assert main(["bench", "--part", "enhancers", "--enhancers", "gamma", "--reference", "dce"]) == 2
    err = capsys.readouterr().err
    assert "--reference 'dce' is not one of --enhancers" in err and len(err.strip().splitlines()) == 1
    assert main(["bench", "--part", "enhancers", "--sizes", "12,x"]) == 2
    assert "--sizes must be integers" in capsys.readouterr().err
    assert main(["bench", "--part", "enhancers", "--slow-repeats", "0"]) == 2
    assert "--slow-repeats must be at least 1" in capsys.readouterr().err
