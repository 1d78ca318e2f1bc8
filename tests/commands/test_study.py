"""``nighttrack study light``: levels generated once, three chains per level, table/JSON/plot files."""

from __future__ import annotations

import json

import pytest

from nighttrack.cli import main
from nighttrack.commands.study import Scenes, check_levels, default_levels
from nighttrack.errors import InputContractError

pytest.importorskip("nighttrack.trackers")


def test_default_levels_are_log_spaced_from_dusk_to_the_darkest():
    levels = default_levels()
    assert len(levels) >= 6 and levels[0] == 0.1 and levels[-1] == 0.002
    ratios = [a / b for a, b in zip(levels, levels[1:])]
    assert max(ratios) / min(ratios) < 1.1
    assert check_levels([0.002, 0.1, 0.01]) == [0.1, 0.01, 0.002]
    with pytest.raises(InputContractError, match="--levels"):
        check_levels([0.1, 1.5])
    with pytest.raises(InputContractError, match="repeated"):
        check_levels([0.1, 0.1])


def test_study_light_tiny(tmp_path, capsys):
    from nighttrack.benchmarks import evaluate_tracker, load_benchmark

    res, data, out = tmp_path / "res", tmp_path / "data", tmp_path / "study"
    argv = ["study", "light", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma",
            "--denoiser", "bilateral", "--levels", "0.002", "0.05", "--sequences", "2", "--frames", "8",
            "--size", "160x90", "--data", str(data), "--results", str(res), "--out", str(out),
            "--workers", "1", "--executor", "serial", "--bootstrap", "300"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "generated in" in text and "ΔAUC % [95% CI]" in text
    for name in ("light_study.txt", "light_study.json", "light_study.png", "light_study.pdf"):
        assert (out / name).is_file()
    record = json.loads((out / "light_study.json").read_text())
    assert record["levels"] == [0.05, 0.002]  # dusk first
    assert all(v is not None and v > 0 for v in record["generation_s"].values())
    scenes = Scenes("mini", 2, 8, 0, (160, 90))
    for row in record["rows"]:
        bench = load_benchmark(data / scenes.level_name(row["light"]))
        assert row["benchmark"] == bench.name and len(bench) == 2
        for key, chain in record["chains"].items():
            ev = evaluate_tracker(bench, res, chain["run"])
            assert row[key]["auc"] == pytest.approx(ev.success_auc, abs=1e-12)
            assert row[key]["p20"] == pytest.approx(ev.precision_20, abs=1e-12)
        gain = row["gain"]["auc"]
        enhanced, denoised = row["enhanced"]["auc"], row["denoised"]["auc"]
        assert gain["estimate"] == pytest.approx((denoised - enhanced) / enhanced * 100)
        assert gain["low"] <= gain["estimate"] + 1e-9 and gain["high"] >= gain["estimate"] - 1e-9
        assert set(row["sequences"]["raw"]) == {s.name for s in bench}
    assert [c["run"] for c in record["chains"].values()] == [
        "siamrpnpp-alex-narrow", "siamrpnpp-alex-narrow+gamma", "siamrpnpp-alex-narrow+gamma+bilateral"
    ]  # fmt: skip
    # a rerun reuses the levels and every result
    assert main([*argv, "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "all levels reused" in text and text.count("0 run, 2 already done") == 6


def test_study_light_needs_both_stages(tmp_path, capsys):
    argv = ["study", "light", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma",
            "--denoiser", "none", "--levels", "0.05", "--data", str(tmp_path)]  # fmt: skip
    assert main(argv) == 2
    assert "needs an enhancer and a denoiser" in capsys.readouterr().err
