"""``nighttrack bench`` (per-stage ms, shares, JSON) and ``nighttrack ablate`` (four chains, table files)."""

from __future__ import annotations

import json

import pytest

from nighttrack.cli import main
from tests.commands.bench_fixture import make_benchmark

pytest.importorskip("nighttrack.trackers")


def test_bench_reports_stages_step_and_fps(tmp_path, capsys):
    bench = make_benchmark(tmp_path, sequences=1, frames=5)
    out = tmp_path / "bench.json"
    argv = ["bench", "--tracker", "siamrpnpp", "--variant", "alex-narrow",
            "--enhancer", "gamma", "--denoiser", "cgd", "--denoiser-weights", "random",
            "--denoiser-option", "config=tiny", "--benchmark", str(bench), "--frames", "4",
            "--repeats", "2", "--warmup", "1", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "gamma" in text and "cgd" in text and "end to end" in text
    r = json.loads(out.read_text())
    assert r["run_name"] == "siamrpnpp-alex-narrow+gamma+cgd"
    assert set(r["stages"]) == {"gamma", "cgd"}
    assert r["template_size"] == 127 and r["search_size"] in (255, 287)
    for row in r["stages"].values():
        assert row["template_ms"] > 0 and row["search_ms"] > 0
    assert r["step_ms"]["with_chain"] > 0 and r["step_ms"]["without_chain"] > 0
    assert set(r["share_of_step"]) == {"gamma", "cgd", "tracker", "other"}
    assert r["end_to_end"]["frames"] == 4 and r["end_to_end"]["fps"] > 0


def test_ablate_runs_four_chains_and_writes_the_table(tmp_path, capsys):
    pytest.importorskip("nighttrack.denoisers")
    bench = make_benchmark(tmp_path, sequences=1, frames=4)
    res = tmp_path / "res"
    argv = ["ablate", "--tracker", "siamrpnpp", "--variant", "alex-narrow",
            "--enhancer", "gamma", "--benchmark", str(bench), "--results", str(res), "--workers", "1",
            "--denoiser-option", "config=tiny",
            "--variant-weights", "mkcr=random", "nrtc=random", "full=random"]  # fmt: skip
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    base = "siamrpnpp-alex-narrow+gamma"
    runs = [base, f"{base}+cgd-mkcr", f"{base}+cgd-nrtc", f"{base}+cgd"]
    for run in runs:
        assert (res / "toybench" / run / "seq0.txt").is_file()
    out = res / "ablation" / "toybench" / base
    csv_lines = (out / "ablation.csv").read_text().splitlines()
    assert csv_lines[0].startswith("chain,run,prec,delta_p_percent") and len(csv_lines) == 5
    assert [line.split(",")[1] for line in csv_lines[1:]] == runs
    assert csv_lines[1].split(",")[3] == ""  # the base has no gain
    assert r"\begin{tabular}" in (out / "ablation.tex").read_text()
    assert "Δp %" in captured.out and "CGD: MKCR only" in captured.out
    assert list((out / "plots").glob("*.png"))
    # a rerun reuses every result
    assert main([*argv, "--no-plots"]) == 0
    assert captured.out.count("1 run, 0 already done") == 4
    assert capsys.readouterr().out.count("0 run, 1 already done") == 4
