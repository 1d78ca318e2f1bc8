"""``bench --part precision-auto``: auto resolves to fp32 on a CPU without native bf16 and then gives
fp32's outputs; with native bf16 (faked) it runs bf16 and the outputs-equal flag says they differ."""

from __future__ import annotations

import pytest

from nighttrack.cli import main
from nighttrack.commands.bench_parts import run_part

pytest.importorskip("nighttrack.denoisers")

ARGS = ["--size", "24", "--compiles", "none", "--repeats", "2", "--warmup", "1"]


@pytest.mark.parametrize(("label", "resolved"), [("AVX2", "fp32"), ("AMX", "bf16")])
def test_outputs_equal_exactly_when_auto_is_fp32(label, resolved, monkeypatch, capsys):
    from nighttrack import precision

    monkeypatch.setattr(precision, "cpu_info", lambda: precision.fake_cpu(label))
    result = run_part("precision-auto", ARGS)
    text = capsys.readouterr().out
    assert result["auto_resolves_to"] == resolved and f"precision auto -> {resolved}" in text
    assert (
        result["outputs_equal"] is (resolved == "fp32")
        and result["none"]["outputs_equal"] is result["outputs_equal"]
    )
    row = result["none"]
    assert row["fp32_ms"] > 0 and row["auto_ms"] > 0 and row["auto_over_fp32_paired"] > 0
    assert row["auto_over_fp32"] == pytest.approx(row["auto_ms"] / row["fp32_ms"])
    assert "network" not in result


def test_precision_auto_part_misuse_is_one_line(capsys):
    assert main(["bench", "--part", "precision-auto", "--compiles", "none,graph"]) == 2
    err = capsys.readouterr().err
    assert "--compiles takes none, network, got 'none,graph'" in err and len(err.strip().splitlines()) == 1
