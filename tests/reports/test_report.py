"""evaluate_tracker (length policy, bad input, times), report formats and JSON keys, plots, compare."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from nighttrack.benchmarks import (
    evaluate_tracker,
    list_rules,
    load_benchmark,
    match_length,
    pool_evals,
    write_results,
)

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError, UnknownNameError
from nighttrack.ope_reference import reference_curves
from nighttrack.reports import compare, report
from nighttrack.reports.compare import gain_percent
from nighttrack.reports.plots import legend_labels
from tests.benchmarks.helpers import make_data_seq


@pytest.fixture
def bench(tmp_path):
    root = tmp_path / "UAVDark135"
    make_data_seq(
        root, {"a": 6, "b": 9, "c": 4}, attributes={"a": "1,0,0,0,1", "b": "0,1,0,0,1", "c": "0,0,0,0,0"}
    )
    return load_benchmark(root)


def _write_tracker(results, bench, name, shift, times=False):
    for s in bench:
        t = np.full(len(s.groundtruth), 0.02) if times else None
        write_results(results, bench.name, name, s.name, s.groundtruth + shift, times=t)


def test_evaluate_tracker_matches_reference_mean(tmp_path, bench):
    res = tmp_path / "results"
    _write_tracker(res, bench, "trk", [1.0, -2.0, 0.5, 3.0], times=True)
    ev = evaluate_tracker(bench, res, "trk")
    refs = [reference_curves(s.groundtruth, s.groundtruth + [1.0, -2.0, 0.5, 3.0]) for s in bench]
    assert ev.success_auc == pytest.approx(np.mean([r["success"].mean() for r in refs]))
    assert ev.precision_20 == pytest.approx(np.mean([r["precision"][20] for r in refs]))
    assert ev.frames == 19 and ev.fps == pytest.approx(50.0)
    assert ev.sequences == ["a", "b", "c"]
    assert ev.attribute("IV").sequences == ["a", "b"]
    # results_root may also be the benchmark's own results folder
    assert evaluate_tracker(bench, res / bench.name, "trk").success_auc == ev.success_auc


def test_pool_evals_weights_every_sequence_equally(tmp_path, bench):
    res = tmp_path / "results"
    _write_tracker(res, bench, "trk", [1.0, -2.0, 0.5, 3.0], times=True)
    one = evaluate_tracker(bench, res, "trk")
    sub = one.subset(["a"])
    other = type(one)(**{**sub.__dict__, "benchmark": "split2", "sequences": ["a"]})
    pooled = pool_evals([one, other])
    assert pooled.benchmark == "UAVDark135+split2" and pooled.sequences[-1] == "split2/a"
    assert pooled.sequences[:3] == ["UAVDark135/a", "UAVDark135/b", "UAVDark135/c"]
    scores = list(one.sequence_scores().values()) + list(sub.sequence_scores().values())
    assert pooled.success_auc == pytest.approx(np.mean([s["success_auc"] for s in scores]))
    assert pooled.frames == one.frames + sub.frames and pooled.attributes["UAVDark135/a"]["IV"]
    assert pool_evals([one], "x", prefixes=["night"]).sequences == ["night/a", "night/b", "night/c"]
    for bad, message in (
        ([one, one], "given twice"),
        ([one, type(one)(**{**other.__dict__, "rule": "got10k-otb"})], "different rule sets"),
        ([], "no evaluations"),
    ):
        with pytest.raises(InputContractError, match=message):
            pool_evals(bad)
    with pytest.raises(InputContractError, match="1 prefixes for 2"):
        pool_evals([one, other], prefixes=["p"])


def test_length_policy(tmp_path, bench, caplog):
    gt = np.ones((5, 4))
    with caplog.at_level(logging.WARNING):
        assert match_length(np.ones((7, 4)), 5, source="r.txt").shape == (5, 4)
    assert "7 result lines for 5 ground-truth rows; extra lines cut" in caplog.text
    with pytest.raises(DataFormatError, match=r"r\.txt: 3 result lines for 5 .*--pad"):
        match_length(gt[:3], 5, source="r.txt")
    padded = match_length(gt[:3], 5, pad=True)
    assert padded.shape == (5, 4) and np.isnan(padded[3:]).all()
    res = tmp_path / "results"
    _write_tracker(res, bench, "trk", 0.0)
    path = res / bench.name / "trk" / "b.txt"
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:5]))
    with pytest.raises(DataFormatError, match="b.txt: 5 result lines for 9"):
        evaluate_tracker(bench, res, "trk")
    ev = evaluate_tracker(bench, res, "trk", pad=True)
    assert ev.sequence_scores()["b"]["precision_20"] == pytest.approx(5 / 9)


def test_pytracking_rule_names_the_file_and_pads_zeros(tmp_path, bench):
    res = tmp_path / "results"
    _write_tracker(res, bench, "trk", 0.0)
    path = res / bench.name / "trk" / "b.txt"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3]) + "nan,nan,nan,nan\n" + "".join(lines[4:]))
    assert evaluate_tracker(bench, res, "trk", rule="pysot").frames == 19  # a miss under pysot
    with pytest.raises(DataFormatError, match=r"b\.txt: NaN or negative-size prediction at line 4"):
        evaluate_tracker(bench, res, "trk", rule="pytracking")
    path.write_text("".join(lines[:5]))
    ev = evaluate_tracker(bench, res, "trk", rule="pytracking", pad=True)  # zero rows, carried over
    gt = bench["b"].groundtruth
    padded = np.vstack([gt[:5], np.zeros((4, 4))])
    ref = reference_curves(gt, padded, "pytracking")
    assert ev.sequence_scores()["b"]["precision_20"] == ref["precision"][20]
    assert ev.sequence_scores()["b"]["success_auc"] == pytest.approx(ref["success"].mean())
    carried = reference_curves(gt, np.vstack([gt[:5], np.repeat(gt[4:5], 4, 0)]), "pytracking")
    assert ref["success"].tolist() == carried["success"].tolist()  # zero rows take frame 4's box


def test_bad_results_errors_and_skip_bad(tmp_path, bench):
    res = tmp_path / "results"
    _write_tracker(res, bench, "trk", 0.0)
    folder = res / bench.name / "trk"
    (folder / "zzz.txt").write_text("1,2,3,4\n")
    with pytest.raises(DataFormatError, match=r"zzz\.txt: results for unknown sequence 'zzz'"):
        evaluate_tracker(bench, res, "trk")
    (folder / "zzz.txt").unlink()
    (folder / "a.txt").write_text("1,2,3,4\n1,2,three,4\n")
    with pytest.raises(DataFormatError, match=r"a\.txt:2: non-numeric"):
        evaluate_tracker(bench, res, "trk")
    (folder / "c.txt").unlink()
    ev = evaluate_tracker(bench, res, "trk", skip_bad=True)
    assert ev.sequences == ["b"] and len(ev.warnings) == 2
    _write_tracker(res, bench, "other", 1.0)
    rep = report(res, bench, skip_bad=True)
    assert "note: trk is scored on 1 of 3 sequences" in rep.text
    assert rep.to_dict()["trk"]["warnings"] == ev.warnings
    with pytest.raises(MissingDataError, match="no results folder for tracker 'nobody'"):
        evaluate_tracker(bench, res, "nobody")


def test_report_table_json_csv_latex_and_plots(tmp_path, bench):
    res, out = tmp_path / "results", tmp_path / "out"
    _write_tracker(res, bench, "good", 0.5, times=True)
    _write_tracker(res, bench, "bad_one", 6.0)
    rep = report(res, bench.root, attributes=True, out=out, formats=("table", "csv", "latex"))
    assert list(rep.evals) == ["good", "bad_one"]  # ranked by AUC
    lines = rep.table().splitlines()
    assert "Success" in lines[2] and "FPS" in lines[2]
    good_row = next(line for line in lines if line.startswith("| good"))
    assert f"{rep.evals['good'].success_auc:.3f}" in good_row and "50.0" in good_row
    data = json.loads((out / "report.json").read_text())
    assert list(data) == ["good", "bad_one"]
    entry = data["good"]
    for key in ("success_auc", "precision_20", "norm_precision_20", "success_curve", "precision_curve"):
        assert key in entry
    assert len(entry["success_curve"]) == 21 and len(entry["precision_curve"]) == 51
    assert set(entry["sequences"]) == {"a", "b", "c"}
    assert set(entry["sequences"]["a"]) >= {"success_auc", "precision_20"}
    assert entry["success_auc"] == pytest.approx(np.mean(entry["success_curve"]))
    assert entry["attributes"]["IV"]["n_sequences"] == 2 and entry["attributes"]["OCC"]["n_sequences"] == 0
    assert entry["fps"] == pytest.approx(50.0) and data["bad_one"]["fps"] is None
    csv_lines = (out / "report.csv").read_text().splitlines()
    assert csv_lines[0].startswith("tracker,attribute,sequences,frames,success_auc")
    assert csv_lines[1].startswith("good,ALL,3,19,")
    tex = (out / "report.tex").read_text()
    assert r"\begin{tabular}" in tex and r"bad\_one" in tex and r"\textbf{" in tex
    assert "(IV)" in tex and "(OCC)" not in tex  # one tabular per attribute that has sequences
    assert "OPE on UAVDark135 - Illumination variation (IV)" in (out / "report.txt").read_text()
    assert "- OCC" not in rep.text  # attributes with no sequence print no table
    for kind in ("success", "precision", "norm_precision"):
        for attr in ("ALL", "IV", "FM"):
            for ext in ("png", "pdf"):
                assert (out / "plots" / f"{kind}_{attr}.{ext}").stat().st_size > 0
    assert not (out / "plots" / "success_OCC.png").exists()
    assert (out / "plots" / "scatter_ALL.png").is_file() and (out / "plots" / "scatter_ALL.pdf").is_file()
    assert not list(out.rglob(".*.tmp"))


def test_legend_labels_sorted_with_scores(tmp_path, bench):
    res = tmp_path / "results"
    _write_tracker(res, bench, "good", 0.5)
    _write_tracker(res, bench, "bad", 6.0)
    rep = report(res, bench)
    labels = legend_labels(rep.evals, "success")
    assert labels == [f"[{rep.evals[n].success_auc:.3f}] {n}" for n in ("good", "bad")]
    p = legend_labels(rep.evals, "precision")
    assert p[0].startswith(f"[{rep.evals['good'].precision_20:.3f}]")


@pytest.mark.parametrize("rule", list_rules())
def test_report_every_rule(tmp_path, bench, rule):
    res = tmp_path / "results"
    _write_tracker(res, bench, "t", [2.0, 1.0, 0.0, 0.0])
    rep = report(res, bench, rule=rule)
    assert rep.rule == rule and f"rule {rule}" in rep.text
    refs = [reference_curves(s.groundtruth, s.groundtruth + [2.0, 1.0, 0, 0], rule) for s in bench]
    assert rep.evals["t"].success_auc == pytest.approx(np.mean([r["success"].mean() for r in refs]))


def test_underscore_folders_are_not_trackers(tmp_path, bench):
    res = tmp_path / "results"
    _write_tracker(res, bench, "t", 0.0)
    (res / bench.name / "_reports").mkdir()
    (res / bench.name / "_reports" / "report.txt").write_text("x\n")
    assert list(report(res, bench).evals) == ["t"]


def test_report_errors(tmp_path, bench):
    with pytest.raises(MissingDataError, match="results folder not found"):
        report(tmp_path / "none", bench)
    with pytest.raises(UnknownNameError, match="report format"):
        res = tmp_path / "results"
        _write_tracker(res, bench, "t", 0.0)
        report(res, bench, out=tmp_path / "o", formats=("html",))


def test_gain_percent_from_rounded_values():
    # CGDenoiser Table I: SiamRPN++ + DCE++ 0.422 / 0.388 -> with CGDenoiser 0.459 / 0.455
    assert f"{gain_percent(0.422, 0.459):+.2f}" == "+8.77"
    assert f"{gain_percent(0.388, 0.455):+.2f}" == "+17.27"
    assert gain_percent(0.4224, 0.4586) == gain_percent(0.422, 0.459)  # rounded first
    assert gain_percent(0.0001, 0.5) is None


def test_compare_intervals_equal_a_direct_paired_bootstrap(tmp_path, bench):
    from nighttrack.bootstrap import paired_bootstrap

    res = tmp_path / "results"
    _write_tracker(res, bench, "base", 4.0)
    _write_tracker(res, bench, "base+cgd", [1.0, -1.0, 0.0, 2.0])
    comp = compare(
        res, "base", "base+cgd", benchmark=bench, resamples=300, seed=5, out=tmp_path / "c", plots=False
    )
    rows = comp.rows()
    assert rows[0]["ci_success_auc"] is None and comp.to_dict()["bootstrap"]["resamples"] == 300
    per = {n: evaluate_tracker(bench, res, n).sequence_scores() for n in ("base", "base+cgd")}
    for key in ("success_auc", "precision_20", "norm_precision_20"):
        direct = paired_bootstrap({n: v[key] for n, v in per["base"].items()},
                                  {n: v[key] for n, v in per["base+cgd"].items()}, 300, 5)  # fmt: skip
        assert rows[1][f"ci_{key}"] == pytest.approx(direct.to_dict(), nan_ok=True)
    ci = rows[1]["ci_success_auc"]
    assert f"[{ci['low']:+.1f}, {ci['high']:+.1f}])" in comp.table() and "300 resamples" in comp.table()
    assert "ci_success_auc" not in compare(res, "base", "base+cgd", benchmark=bench).rows()[1]


def test_compare_table_json_plots(tmp_path, bench):
    res, out = tmp_path / "results", tmp_path / "cmp"
    _write_tracker(res, bench, "base", 4.0)
    _write_tracker(res, bench, "base+cgd", 1.0)
    _write_tracker(res, bench, "base+nlm", 2.0)
    comp = compare(
        res, "base", ["base+cgd", "base+nlm"], benchmark=bench, out=out, labels={"base": "SiamRPN++"}
    )
    rows = comp.rows()
    assert [r["tracker"] for r in rows] == ["base", "base+cgd", "base+nlm"] and rows[0][
        "d_success_auc"
    ] is None
    b, s = comp.evals["base"].success_auc, comp.evals["base+cgd"].success_auc
    assert rows[1]["d_success_auc"] == pytest.approx((round(s, 3) - round(b, 3)) / round(b, 3) * 100)
    assert f"({rows[1]['d_success_auc']:+.2f}%)" in comp.table() and "SiamRPN++" in comp.table()
    assert json.loads((out / "compare.json").read_text())["base"] == "base"
    assert (out / "plots" / "compare_success.png").is_file() and (
        out / "plots" / "compare_precision.pdf"
    ).is_file()
    rep = report(res, bench)
    assert compare(rep, "base", "base+cgd").rows()[1]["success_auc"] == s
    with pytest.raises(UnknownNameError, match="unknown tracker 'basee'"):
        compare(rep, "basee", "base+cgd")
