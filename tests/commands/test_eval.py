"""``nighttrack eval`` end to end on a tiny on-disk benchmark: results, report, resume, bad input."""

from __future__ import annotations

import json

import pytest

from nighttrack.cli import main
from tests.commands.bench_fixture import make_benchmark

pytest.importorskip("nighttrack.trackers")


def _eval(capsys, *argv):
    rc = main(["eval", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_eval_identity_writes_results_report_and_resumes(tmp_path, capsys):
    bench = make_benchmark(tmp_path)
    res = tmp_path / "res"
    rc, out, err = _eval(
        capsys, "--tracker", "identity", "--benchmark", str(bench), "--results", str(res), "--workers", "2"
    )
    assert rc == 0, err
    assert "2 run, 0 already done, 0 failed" in out
    assert "OPE on toybench" in out and "identity" in out
    for seq in ("seq0", "seq1"):
        lines = (res / "toybench" / "identity" / f"{seq}.txt").read_text().splitlines()
        assert len(lines) == 6
        assert (res / "toybench" / "identity" / "times" / f"{seq}_time.txt").is_file()
    manifest = json.loads((res / "toybench" / "identity" / "manifest.json").read_text())
    assert manifest["chain"]["tracker"] == "identity" and manifest["software"]["torch"]
    folder = res / "reports" / "toybench" / "pysot"  # the one reports folder, as `nighttrack report`'s
    scores = json.loads((folder / "report.json").read_text())["identity"]
    assert 0.0 <= scores["success_auc"] <= 1.0 and len(scores["success_curve"]) == 21
    assert (folder / "report.html").is_file() and (folder / "plots" / "scatter_ALL.png").is_file()
    # one line per report folder, not one per file
    wrote = [line for line in out.splitlines() if line.startswith("wrote ")]
    assert len(wrote) == 1 and wrote[0].startswith(
        f"wrote {len(list(folder.rglob('*.*')))} files to {folder}:"
    )
    assert "report.html" in wrote[0] and "plots/" in wrote[0]
    assert "fps throughput (frames / wall s)" in out and "fps per worker (frames / tracker s)" in out
    # seq0's square moves 1 px/frame, seq1's 2 px/frame: a static box loses more on seq1
    seqs = scores["sequences"]
    assert seqs["seq0"]["success_auc"] > seqs["seq1"]["success_auc"]
    rc, out, _ = _eval(capsys, "--tracker", "identity", "--benchmark", str(bench), "--results", str(res))
    assert rc == 0 and "0 run, 2 already done" in out


def test_eval_corrupt_frame_lists_failure(tmp_path, capsys):
    bench = make_benchmark(tmp_path)
    bad = bench / "data_seq" / "seq1" / "00003.jpg"
    bad.write_bytes(b"garbage")
    res = tmp_path / "res"
    rc, out, _ = _eval(
        capsys, "--tracker", "identity", "--benchmark", str(bench), "--results", str(res), "--workers", "2"
    )
    assert rc == 1
    assert "FAILED seq1" in out and str(bad) in out
    assert (res / "toybench" / "identity" / "seq0.txt").is_file()
    assert not (res / "toybench" / "identity" / "seq1.txt").exists()


def test_eval_sequence_subset(tmp_path, capsys):
    bench = make_benchmark(tmp_path, sequences=3)
    res = tmp_path / "res"
    rc, out, err = _eval(
        capsys,
        "--tracker",
        "identity",
        "--benchmark",
        str(bench),
        "--results",
        str(res),
        "--sequences",
        "seq2",
    )
    assert rc == 0, err
    assert "1 run" in out and "(1 seq." in out
    assert sorted(
        p.name for p in (res / "toybench" / "identity").glob("seq*.txt") if "_time" not in p.name
    ) == ["seq2.txt"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--tracker", "siamrpnx"], "unknown tracker 'siamrpnx'"),
        (["--tracker", "identity", "--enhancer", "dcee"], "unknown enhancer 'dcee'"),
        (["--tracker", "identity", "--denoiser", "cgdd"], "unknown denoiser 'cgdd'"),
        (["--tracker", "identity", "--sequences", "nope"], "unknown sequence of toybench 'nope'"),
        (["--tracker", "identity", "--denoiser-option", "latent"], "--denoiser-option: expected KEY=VALUE"),
        (
            ["--tracker", "identity", "--denoiser", "cgd", "--denoiser-option", "latnt=mean"],
            "denoiser cgd options: unknown option latnt (did you mean 'latent'?)",
        ),
        (["--tracker", "identity", "--tracker-option", "x=1"], "tracker identity options: takes no options"),
    ],
)
def test_eval_bad_names_are_one_line_errors(tmp_path, capsys, argv, message):
    bench = make_benchmark(tmp_path, sequences=1, frames=3)
    rc, out, err = _eval(capsys, *argv, "--benchmark", str(bench), "--results", str(tmp_path / "r"))
    assert rc == 2
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_eval_unknown_benchmark_name(tmp_path, capsys):
    rc, _, err = _eval(
        capsys, "--tracker", "identity", "--benchmark", "uavdark999", "--results", str(tmp_path)
    )
    assert rc == 2 and "unknown benchmark 'uavdark999'" in err


def test_eval_baselines_give_the_with_without_comparison(tmp_path, capsys):
    bench = make_benchmark(tmp_path, sequences=2, frames=4)
    res = tmp_path / "res"
    argv = ["--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma", "--denoiser", "cgd",
            "--denoiser-weights", "random", "--denoiser-option", "config=tiny", "--benchmark", str(bench),
            "--results", str(res), "--workers", "1", "--no-plots", "--baselines"]  # fmt: skip
    rc, out, err = _eval(capsys, *argv)
    assert rc == 0, err
    from nighttrack.pipeline import RunSpec

    # config=tiny is not CGD's default: the runs with the denoiser carry the options' digest
    tiny = "_opts-" + RunSpec(denoiser="cgd", denoiser_options={"config": "tiny"}).run_name.split("_opts-")[1]
    full = f"siamrpnpp-alex-narrow+gamma+cgd{tiny}"
    for run in ("siamrpnpp-alex-narrow", "siamrpnpp-alex-narrow+gamma", f"siamrpnpp-alex-narrow+cgd{tiny}"):
        assert f"{run} on toybench: 2 run" in out
    assert "without denoiser:" in out and "without stages:" in out and "%) |" not in out  # Δ% cells ...
    assert "% [" in out  # ... each with its interval
    folder = res / "reports" / "toybench" / "pysot"
    comp = folder / f"{full}_vs_siamrpnpp-alex-narrow+gamma"
    assert (comp / "compare.json").is_file()
    # every run of the benchmark in the one report (its table and plots), each once
    report = json.loads((folder / "report.json").read_text())
    runs = ("siamrpnpp-alex-narrow", "siamrpnpp-alex-narrow+gamma", f"siamrpnpp-alex-narrow+cgd{tiny}")
    assert set(report) == {*runs, full}
    # the three steps in one table: tracker alone, + enhancer, + enhancer + denoiser, each gain with its
    # 95 % paired bootstrap interval
    assert "the chain step by step" in out and "+ enhancer + denoiser" in out
    chain_dir = folder / f"{full}_chain"
    chain = json.loads((chain_dir / "compare.json").read_text())
    assert chain["base"] == "siamrpnpp-alex-narrow" and len(chain["stages"]) == 2
    assert chain["bootstrap"]["resamples"] == 10_000 and chain["rows"][1]["ci_success_auc"]["n"] == 2
    step_table = out.split("the chain step by step")[1]
    assert "95% paired bootstrap CI" in step_table
    # one line per folder: the report, three comparisons, the chain
    wrote = [line for line in out.splitlines() if line.startswith("wrote ")]
    assert len(wrote) == 5 and all(" files to " in line for line in wrote)
    # other options are another chain: its own folder by default; the manifest guard refuses them
    # under the first run's name
    other = [*argv[:-1], "--denoiser-option", "latent=sample"]
    rc, _, err = _eval(capsys, *other, "--name", full)
    assert rc == 2 and "another chain" in err and "denoiser_options" in err
    rc, out, err = _eval(capsys, *other)
    assert rc == 0 and "+gamma+cgd_opts-" in out and f"{full} on" not in out, err


def test_eval_without_benchmark_uses_synthdark_default(tmp_path, capsys, monkeypatch):
    synthdark = pytest.importorskip("nighttrack.synthdark")
    bench = make_benchmark(tmp_path, name="synthdark-mini", sequences=1, frames=3)
    calls = []
    monkeypatch.setattr(synthdark, "default_benchmark", lambda *a, **k: calls.append(1) or bench)
    rc, out, err = _eval(capsys, "--tracker", "identity", "--results", str(tmp_path / "r"), "--no-plots")
    assert rc == 0, err
    assert calls == [1] and "identity on synthdark-mini: 1 run" in out


def test_eval_then_report_one_folder_json_stdout_and_partial_runs(tmp_path, capsys):
    bench = make_benchmark(tmp_path, sequences=3)
    res = tmp_path / "res"
    common = ["--benchmark", str(bench), "--results", str(res), "--workers", "1", "--no-plots"]
    assert _eval(capsys, "--tracker", "identity", *common)[0] == 0
    # a second run on one sequence only: partial on the benchmark
    rc, out, err = _eval(capsys, "--tracker", "identity", "--name", "part", "--sequences", "seq2", *common)
    assert rc == 0, err
    report_argv = ["report", "--results", str(res), "--benchmark", str(bench), "--no-plots"]
    rc = main(report_argv)
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "part (1 of 3; no seq0, seq1)" in err and "--skip-bad" in err and "--trackers identity" in err
    # --format json alone: stdout is one JSON document, the other lines go to stderr
    assert main([*report_argv, "--trackers", "identity", "--format", "json"]) == 0
    printed = capsys.readouterr()
    assert set(json.loads(printed.out)) == {"identity"} and "wrote " in printed.err
    # eval and report write to the same reports folder
    folder = res / "reports" / "toybench" / "pysot"
    assert f"to {folder}:" in printed.err
    assert main([*report_argv, "--skip-bad"]) == 0
    printed = capsys.readouterr().out
    assert "part is scored on 1 of 3 sequences" in printed and f"to {folder}:" in printed
