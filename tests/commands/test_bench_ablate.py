"""``nighttrack bench`` (per-stage ms, shares, JSON) and ``nighttrack ablate`` (four chains, table files)."""

from __future__ import annotations

import json
import logging

import pytest

from nighttrack.cli import main
from tests.commands.bench_fixture import make_benchmark

pytest.importorskip("nighttrack.trackers")


def test_bench_reports_stages_step_and_fps(tmp_path, capsys, monkeypatch):
    from nighttrack import precision

    monkeypatch.setattr(precision, "cpu_info", lambda: precision.fake_cpu("AVX2"))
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
    assert r["run_name"].startswith("siamrpnpp-alex-narrow+gamma+cgd_opts-")  # config=tiny is not the default
    assert set(r["stages"]) == {"gamma", "cgd"}
    assert r["template_size"] == 127 and r["search_size"] in (255, 287)
    for row in r["stages"].values():
        assert row["template_ms"] > 0 and row["search_ms"] > 0
    assert r["step_ms"]["with_chain"] > 0 and r["step_ms"]["without_chain"] > 0
    # the step's shares add up to 100 %, with the whole chain measured as one call (not its stages summed)
    share = r["share_of_step"]
    assert set(share) == {"chain", "tracker", "other"} and sum(share.values()) == pytest.approx(1.0)
    steps = r["per_frame"]["parts"]  # both steps come from the same interleaved passes
    step_cpu = steps["chain (gamma+cgd)"]["frame_cpu_ms"]  # on the CPU the shares are of CPU times
    assert r["share_basis"] == "cpu" and r["chain"]["search_cpu_ms"] > 0
    assert share["chain"] == pytest.approx(r["chain"]["search_cpu_ms"] / step_cpu)
    assert share["tracker"] == pytest.approx(steps["tracker alone"]["frame_cpu_ms"] / step_cpu)
    assert set(r["stage_share_of_step"]) == {"gamma", "cgd"}
    assert r["step_ms"]["with_chain"] == steps["chain (gamma+cgd)"]["frame_wall_ms"]
    rows = [line for line in text.splitlines() if line.rstrip().endswith("%")]
    parts = [line for line in rows if not line.startswith(("  ", "tracker step"))]
    top = [float(line.split()[-1].rstrip("%")) for line in parts]
    assert len(top) == 3 and sum(top) == pytest.approx(100.0, abs=0.2)
    assert "whole chain (measured)" in text and "frames / wall s" in text
    assert r["end_to_end"]["frames"] == 4 and r["end_to_end"]["fps"] > 0
    # the header: on an AVX2-only CPU auto is fp32 and bf16 is emulated, not timed by default
    assert "capability: AVX2" in text and "native bf16: no" in text and "torch threads: 1" in text
    assert r["machine"]["capability"] == "AVX2" and r["resolved_precision"] == "fp32"
    assert set(r["precisions"]) == {"fp32", "bf16"}
    assert r["precisions"]["fp32"]["native"] and r["precisions"]["fp32"]["step_ms"] > 0
    assert set(r["precisions"]["fp32"]["stages"]) == {"gamma", "cgd"}
    assert not r["precisions"]["bf16"]["native"] and "--all-precisions" in r["precisions"]["bf16"]["skipped"]
    assert "bf16 (emulated)" in text and "fp32 (native) *" in text


def test_bench_header_on_an_amx_cpu_times_native_bf16(tmp_path, capsys, monkeypatch):
    from nighttrack import precision

    monkeypatch.setattr(precision, "cpu_info", lambda: precision.fake_cpu("AMX"))
    bench = make_benchmark(tmp_path, sequences=1, frames=4)
    out = tmp_path / "bench.json"
    argv = ["bench", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
            "--enhancer", "gamma", "--benchmark", str(bench), "--frames", "4",
            "--repeats", "1", "--warmup", "0", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    r = json.loads(out.read_text())
    assert "capability: AMX" in text and "native bf16: yes" in text and "Sapphire Rapids" in text
    assert r["resolved_precision"] == "bf16" and r["run_name"].endswith("_bf16")
    assert r["precisions"]["bf16"]["native"] and r["precisions"]["bf16"]["step_ms"] > 0
    assert r["precisions"]["fp32"]["stages"]["gamma"] > 0 and r["precisions"]["fp32"]["step_ms"] > 0
    assert "bf16 (native) *" in text and "--precision auto runs bf16 here" in text


def test_ablate_runs_the_chains_and_writes_the_table(tmp_path, capsys, caplog):
    pytest.importorskip("nighttrack.denoisers")
    bench = make_benchmark(tmp_path, sequences=1, frames=4)
    res = tmp_path / "res"
    argv = ["ablate", "--tracker", "siamrpnpp", "--variant", "alex-narrow",
            "--enhancer", "gamma", "--benchmark", str(bench), "--results", str(res), "--workers", "1",
            "--denoiser-option", "config=tiny",
            "--variant-weights", "mkcr=random", "nrtc=random", "full=random"]  # fmt: skip
    with caplog.at_level(logging.INFO):
        rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "no day-copy row" in caplog.text  # toybench has no day/ folder: the row is skipped
    from nighttrack.pipeline import RunSpec

    base = "siamrpnpp-alex-narrow+gamma"
    tiny = "_opts-" + RunSpec(denoiser="cgd", denoiser_options={"config": "tiny"}).run_name.split("_opts-")[1]
    runs = ["siamrpnpp-alex-narrow", base] + [f"{base}+{d}{tiny}" for d in ("cgd-mkcr", "cgd-nrtc", "cgd")]
    for run in runs:
        assert (res / "toybench" / run / "seq0.txt").is_file()
    out = res / "ablation" / "toybench" / base
    csv_lines = (out / "ablation.csv").read_text().splitlines()
    assert csv_lines[0].startswith("chain,run,prec,delta_p_percent") and len(csv_lines) == 6
    assert [line.split(",")[1] for line in csv_lines[1:]] == runs
    assert csv_lines[2].split(",")[3] == ""  # the baseline has no gain
    assert r"\begin{tabular}" in (out / "ablation.tex").read_text()
    assert "Δp %" in captured.out and "CGD: MKCR only" in captured.out and "raw night" in captured.out
    assert list((out / "plots").glob("*.png"))
    wrote = [line for line in captured.out.splitlines() if line.startswith("wrote ")]
    assert len(wrote) == 1 and f"files to {out}: " in wrote[0]  # one line for the folder, not per file
    # a rerun reuses every result
    assert main([*argv, "--no-plots"]) == 0
    assert captured.out.count("1 run, 0 already done") == 5
    assert capsys.readouterr().out.count("0 run, 1 already done") == 5


def test_ablate_day_row_and_bootstrap_intervals(tmp_path, capsys):
    """With a day/ copy: the upper-bound row; Δ intervals equal a direct bootstrap of the results files."""
    pytest.importorskip("nighttrack.denoisers")
    from nighttrack.benchmarks import evaluate_tracker, load_benchmark

    from nighttrack.bootstrap import paired_bootstrap

    bench = make_benchmark(tmp_path, sequences=3, frames=4)
    make_benchmark(bench, name="day", sequences=3, frames=4)  # same annotations, in <root>/day
    res = tmp_path / "res"
    argv = ["ablate", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma",
            "--benchmark", str(bench), "--results", str(res), "--workers", "1", "--executor", "serial",
            "--denoiser-option", "config=tiny", "--variant-weights", "mkcr=random", "nrtc=random",
            "full=random", "--bootstrap", "500", "--bootstrap-seed", "3", "--no-plots"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "upper bound" in text and "[95% CI]" in text
    out = res / "ablation" / "toybench" / "siamrpnpp-alex-narrow+gamma"
    record = json.loads((out / "ablation.json").read_text())
    keys = [r["key"] for r in record["rows"]]
    assert keys == ["day", "raw", "base", "mkcr", "nrtc", "full"]
    assert record["day_benchmark"] == "toybench-day" and record["bootstrap"]["resamples"] == 500
    assert (res / "toybench-day" / "siamrpnpp-alex-narrow" / "seq2.txt").is_file()
    rows = {r["key"]: r for r in record["rows"]}
    assert rows["base"]["dp_ci"] is None and rows["base"]["dp"] is None
    night = load_benchmark(bench)
    base_ev = evaluate_tracker(night, res, rows["base"]["run"])
    for key in ("day", "full"):
        bm = load_benchmark(bench / "day") if key == "day" else night
        ev = evaluate_tracker(bm, res / "toybench-day" if key == "day" else res, rows[key]["run"])
        assert rows[key]["succ"] == pytest.approx(ev.success_auc, abs=1e-12)
        assert set(rows[key]["sequences"]) == {"seq0", "seq1", "seq2"}
        scores = ev.sequence_scores()
        direct = paired_bootstrap(
            {n: s["success_auc"] for n, s in base_ev.sequence_scores().items()},
            {n: s["success_auc"] for n, s in scores.items()}, 500, 3,
        )  # fmt: skip
        assert rows[key]["ds_ci"] == pytest.approx(direct.to_dict(), nan_ok=True)
    latex = (out / "ablation.tex").read_text()
    assert r"\scriptsize" in latex and "upper bound" in latex
    # --no-day drops the row; --bootstrap 0 drops the intervals
    assert main([*argv, "--no-day", "--bootstrap", "0"]) == 0
    record = json.loads((out / "ablation.json").read_text())
    assert [r["key"] for r in record["rows"]][0] == "raw" and record["rows"][-1]["ds_ci"] is None
    assert "[95% CI]" not in capsys.readouterr().out


def test_ablate_pools_several_benchmarks(tmp_path, capsys):
    """--pool: each benchmark's table, and one over all their sequences (names prefixed, day rows paired)."""
    pytest.importorskip("nighttrack.denoisers")
    import numpy as np
    from nighttrack.benchmarks import evaluate_tracker, load_benchmark

    from nighttrack.bootstrap import paired_bootstrap

    benches = []
    for name, n in (("splita", 2), ("splitb", 3)):  # both hold seq0 and seq1: the prefixes keep them apart
        bench = make_benchmark(tmp_path, name=name, sequences=n, frames=4)
        make_benchmark(bench, name="day", sequences=n, frames=4)
        benches.append(bench)
    res = tmp_path / "res"
    argv = ["ablate", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma",
            "--benchmark", str(benches[0]), "--pool", str(benches[1]), "--results", str(res),
            "--workers", "1", "--executor", "serial", "--denoiser-option", "config=tiny",
            "--variant-weights", "mkcr=random", "nrtc=random", "full=random", "--bootstrap", "400",
            "--no-plots"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "Ablation on splita+splitb (5 seq." in text and "Ablation on splitb (3 seq." in text
    base = "siamrpnpp-alex-narrow+gamma"
    for name in ("splita", "splitb"):
        assert (res / "ablation" / name / base / "ablation.json").is_file()
    record = json.loads((res / "ablation" / "pooled-2" / base / "ablation.json").read_text())
    assert record["sequences"] == 5 and [p["sequences"] for p in record["pooled"]] == [2, 3]
    assert record["day_benchmark"] == "splita-day+splitb-day"
    rows = {r["key"]: r for r in record["rows"]}
    assert list(rows) == ["day", "raw", "base", "mkcr", "nrtc", "full"]
    names = {f"{b}/seq{i}" for b, n in (("splita", 2), ("splitb", 3)) for i in range(n)}
    assert set(rows["day"]["sequences"]) == names  # the day copies' sequences pair with the night ones
    for key in ("day", "full", "base"):
        scores = {}
        for bench in benches:
            night = load_benchmark(bench)
            bm = load_benchmark(bench / "day") if key == "day" else night
            root = res / f"{night.name}-day" if key == "day" else res
            for seq, s in evaluate_tracker(bm, root, rows[key]["run"]).sequence_scores().items():
                scores[f"{night.name}/{seq}"] = s
        assert rows[key]["succ"] == pytest.approx(np.mean([s["success_auc"] for s in scores.values()]))
        assert rows[key]["prec"] == pytest.approx(np.mean([s["precision_20"] for s in scores.values()]))
        if key == "base":
            base_scores = scores
    direct = paired_bootstrap(
        {n: s["success_auc"] for n, s in base_scores.items()},
        {n: rows["full"]["sequences"][n]["success_auc"] for n in base_scores}, 400, 0,
    )  # fmt: skip
    assert rows["full"]["ds_ci"] == pytest.approx(direct.to_dict(), nan_ok=True)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--pool", "SELF"], "given twice"),
        (["--pool", "OTHER", "--sequences", "seq0"], "--sequences and --pool"),
    ],
)
def test_ablate_pool_errors_are_one_line(tmp_path, capsys, extra, message):
    bench = make_benchmark(tmp_path, sequences=1, frames=3)
    other = make_benchmark(tmp_path, name="other", sequences=1, frames=3)
    extra = [{"SELF": str(bench), "OTHER": str(other)}.get(a, a) for a in extra]
    argv = ["ablate", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma",
            "--benchmark", str(bench), "--results", str(tmp_path / "res"), *extra]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_ablate_rows_and_bench_of_a_correlation_filter_tracker(tmp_path, capsys):
    """``--rows raw base full``: raw / + enhancer / + enhancer + CGD for a CF tracker, the day row left
    out; ``bench`` times its stages at the tracker's working size."""
    cv2 = pytest.importorskip("cv2")
    if not hasattr(cv2, "TrackerCSRT_Params"):
        pytest.skip("OpenCV without the contrib tracking module")
    bench = make_benchmark(tmp_path, sequences=2, frames=4)
    make_benchmark(bench, name="day", sequences=2, frames=4)
    res = tmp_path / "res"
    argv = ["ablate", "--tracker", "kcf", "--enhancer", "gamma", "--rows", "raw", "full",
            "--benchmark", str(bench), "--results", str(res), "--workers", "1", "--executor", "serial",
            "--denoiser-option", "config=tiny", "--variant-weights", "full=random", "--bootstrap", "200",
            "--no-plots"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    record = json.loads((res / "ablation" / "toybench" / "kcf+gamma" / "ablation.json").read_text())
    assert [r["key"] for r in record["rows"]] == ["raw", "base", "full"]  # the baseline always; no day
    # config=tiny is not CGD's default: the run with the denoiser carries the options' digest
    assert (
        record["rows"][2]["run"].startswith("kcf+gamma+cgd_opts-") and record["rows"][0]["ds_ci"] is not None
    )
    assert not (res / "toybench-day").exists()
    capsys.readouterr()
    out = tmp_path / "bench.json"
    argv = ["bench", "--tracker", "csrt", "--enhancer", "gamma", "--benchmark", str(bench), "--frames", "3",
            "--repeats", "1", "--warmup", "0", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    r = json.loads(out.read_text())
    assert r["run_name"] == "csrt+gamma" and r["search_size"] == 256  # the CF tracker's stage_size
    assert r["step_ms"]["with_chain"] > 0 and "tracker alone" in capsys.readouterr().out
