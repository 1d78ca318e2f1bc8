"""``nighttrack bench --part ope``: the vectorised scorer and the pysot-toolkit-style reference give the
same curves under every rule, and the part reports a difference when there is one."""

from __future__ import annotations

from nighttrack.benchmarks import list_rules

from nighttrack.commands.bench_parts import ope, run_part

ARGS = ["--frames", "400", "--sequences", "3", "--repeats", "1", "--warmup", "0"]


def test_both_scorers_give_the_same_curves_under_every_rule(capsys):
    result = run_part("ope", ARGS)
    text = capsys.readouterr().out
    assert set(result["rules"]) == set(list_rules())
    for rule, row in result["rules"].items():
        assert row["same_curves"] is True, rule
        assert row["ours_wall_ms"] > 0 and row["reference_cpu_ms"] > 0 and row["ratio_wall"] > 0
        assert f"{rule:<14}" in text
    assert result["frames"] == 400 and result["sequences"] == 3


def test_a_reference_that_differs_is_reported(monkeypatch, capsys):
    exact = ope.reference

    def off_by_one_frame(gts, preds, rule):
        curves = exact(gts, preds, rule)
        curves[0, 5] += 1 / len(gts[0])  # one more frame above the sixth IoU threshold in sequence 0
        return curves

    monkeypatch.setattr(ope, "reference", off_by_one_frame)
    result = run_part("ope", ARGS)
    capsys.readouterr()
    assert not any(row["same_curves"] for row in result["rules"].values())
