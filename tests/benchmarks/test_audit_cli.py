"""audit_benchmark counts, and the report / audit commands (one-line errors, exit codes, files)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from nighttrack.benchmarks import audit_benchmark, load_benchmark, write_results

from nighttrack.cli import main

from .helpers import make_data_seq, write_boxes, write_image


@pytest.fixture
def dirty(tmp_path):
    root = tmp_path / "DarkTrack2021"
    make_data_seq(root, {"car_1": 6, "car_2": 3}, digits=6)
    gt = np.array(
        [[1, 2, 3, 4], [np.nan] * 4, [0, 0, 0, 0], [0, 5, 3, 4], [5, -1, 3, 4], [5, 5, 0, 4]], float
    )
    write_boxes(root / "anno" / "car_1.txt", gt)
    frames = root / "data_seq" / "car_2"
    (frames / "000002.jpg").unlink()  # a gap in the numbering
    (frames / "000003.jpg").write_bytes(b"not an image")
    write_image(frames / "000004.jpg")
    return root


def test_audit_counts(dirty):
    audit = audit_benchmark(load_benchmark(dirty))
    a, b = audit.sequences
    assert (a.name, a.frames, a.annotations, a.mismatch) == ("car_1", 6, 6, 0)
    assert (a.nan_rows, a.zero_rows, a.nonpositive_size, a.nonpositive_origin) == (1, 1, 2, 3)
    assert (b.frames, b.annotations, b.mismatch, b.missing_images, b.unreadable_images) == (3, 3, 0, 1, 1)
    totals = audit.totals()
    assert totals["nan_rows"] == 1 and totals["sequences"] == 2 and totals["unreadable_images"] == 1
    text = audit.table()
    assert "car_1" in text and "TOTAL (2 seq.)" in text
    assert audit.to_dict()["sequences"]["car_2"]["missing_images"] == 1


def test_audit_decode_and_json_images(tmp_path, dirty):
    assert audit_benchmark(load_benchmark(dirty), decode=True).sequences[1].unreadable_images == 1
    assert audit_benchmark(load_benchmark(dirty), check_images=False).sequences[1].unreadable_images == 0
    idx = tmp_path / "idx.json"
    idx.write_text(json.dumps({"s": {"img_names": ["s/1.jpg", "s/2.jpg"], "gt_rect": [[1, 1, 2, 2]] * 2}}))
    write_image(tmp_path / "s" / "1.jpg")
    assert audit_benchmark(load_benchmark(idx)).sequences[0].missing_images == 1


def test_audit_command(tmp_path, dirty, capsys):
    assert main(["audit", str(dirty), "--all", "--json", str(tmp_path / "a.json")]) == 0
    out = capsys.readouterr().out
    assert "Audit of DarkTrack2021" in out and "car_2" in out
    assert json.loads((tmp_path / "a.json").read_text())["totals"]["zero_rows"] == 1


def test_report_command(tmp_path, dirty, capsys):
    bench = load_benchmark(dirty)
    res = tmp_path / "results"
    for s in bench:
        write_results(res, bench.name, "trk", s.name, np.nan_to_num(s.groundtruth) + 1.0)
        write_results(res, bench.name, "trk+cgd", s.name, np.nan_to_num(s.groundtruth))
    out = tmp_path / "rep"
    rc = main(["report", "--results", str(res), "--benchmark", str(dirty), "--out", str(out),
               "--format", "table", "json", "--base", "trk", "--stage", "trk+cgd",
               "--per-sequence"])  # fmt: skip
    assert rc == 0
    printed = capsys.readouterr().out
    assert (
        "Per-sequence OPE on DarkTrack2021" in printed and "| car_2" in printed and "trk+cgd P@20" in printed
    )
    assert "OPE on DarkTrack2021" in printed and "| trk+cgd" in printed and "% [" in printed  # gain, interval
    data = json.loads((out / "report.json").read_text())
    assert set(data) == {"trk", "trk+cgd"} and (out / "plots" / "success_ALL.pdf").is_file()
    assert (out / "compare.txt").is_file()
    # default output folder, no --out
    assert main(["report", "--results", str(res), "--benchmark", str(dirty), "--no-plots"]) == 0
    assert (res / "reports" / "DarkTrack2021" / "pysot" / "report.json").is_file()


def test_report_pools_the_comparison_over_benchmarks(tmp_path, capsys):
    from nighttrack.benchmarks import evaluate_tracker, pool_evals

    from .helpers import make_data_seq

    res, benches = tmp_path / "results", []
    for name, seqs in (("splitA", {"a": 6, "b": 5}), ("splitB", {"a": 7, "c": 4, "d": 5})):
        make_data_seq(tmp_path / name, seqs)
        bench = load_benchmark(tmp_path / name)
        for k, s in enumerate(bench):
            write_results(res, bench.name, "trk", s.name, s.groundtruth + 3.0)
            write_results(res, bench.name, "trk+cgd", s.name, s.groundtruth + [1.0, 0.5 * k, 0.0, 2.0])
        benches.append(bench)
    argv = ["report", "--results", str(res), "--benchmark", str(tmp_path / "splitA"), "--no-plots",
            "--base", "trk", "--stage", "trk+cgd", "--pool", str(tmp_path / "splitB"),
            "--bootstrap", "200"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "on splitA+splitB" in printed and "5 sequences, 95% paired bootstrap CI" in printed
    data = json.loads((res / "reports" / "pooled-2" / "pysot" / "compare.json").read_text())
    pooled = pool_evals([evaluate_tracker(b, res, "trk+cgd") for b in benches])
    assert data["rows"][1]["success_auc"] == pytest.approx(pooled.success_auc)
    assert data["rows"][1]["ci_success_auc"]["n"] == 5 and data["bootstrap"]["resamples"] == 200
    common = ["report", "--results", str(res), "--benchmark", str(tmp_path / "splitA"), "--no-plots"]
    twice = [*common, "--base", "trk", "--stage", "trk+cgd", "--pool", str(tmp_path / "splitA")]
    no_base = [*common, "--pool", str(tmp_path / "splitB")]
    for bad, message in ((twice, "given twice"), (no_base, "give --base and --stage")):
        assert main(bad) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1


def test_report_command_bad_input_is_one_line(tmp_path, dirty, capsys):
    bench = load_benchmark(dirty)
    res = tmp_path / "results"
    for s in bench:
        write_results(res, bench.name, "trk", s.name, np.ones((len(s.groundtruth), 4)))
    (res / bench.name / "trk" / "car_2.txt").write_text("1,2,3,4\n1,2,3\n1,2,3,4\n")
    rc = main(["report", "--results", str(res), "--benchmark", str(dirty), "--no-plots"])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("nighttrack: error:")]
    assert rc == 2 and len(errors) == 1 and "car_2.txt:2: expected 4 fields" in errors[0]
    assert "Traceback" not in err
    rc = main(["report", "--results", str(res), "--benchmark", str(dirty), "--no-plots", "--skip-bad"])
    printed = capsys.readouterr().out
    assert rc == 0 and "| trk" in printed and "(1 seq., rule pysot)" in printed
    assert "ground truth: 9 rows, 1 NaN, 1 all-zero, 2 with w or h <= 0, 3 with x or y <= 0" in printed
    assert main(["report", "--results", str(res), "--benchmark", str(tmp_path / "nope")]) == 2
    assert "benchmark not found" in capsys.readouterr().err


def test_audit_compares_with_published_facts(tmp_path):
    root = tmp_path / "DarkTrack2021"
    make_data_seq(root, {"person_9": 298, "zzz_extra": 2}, digits=6)
    gt = np.tile([1295.0, 255.0, 15.0, 43.0], (298, 1))  # the published first box of person_9
    write_boxes(root / "anno" / "person_9.txt", gt)
    audit = audit_benchmark(load_benchmark(root), check_images=False)
    p9 = audit.sequences[0]
    assert (p9.name, p9.known_frames, p9.init_box_matches, p9.matches_facts) == ("person_9", 342, True, False)
    assert audit.unknown_sequences == ["zzz_extra"] and len(audit.missing_sequences) == 109
    text = audit.table()
    assert "Published" in text and "not in DarkTrack2021: zzz_extra" in text
    assert audit.totals()["differ_from_facts"] == 1
    # a benchmark of an unknown kind has no facts columns
    other = tmp_path / "mine"
    make_data_seq(other, {"s": 2})
    assert "Published" not in audit_benchmark(load_benchmark(other)).table()


def test_audit_lists_every_sequence_by_default(tmp_path, dirty, capsys):
    make_data_seq(dirty, {"clean_1": 3}, digits=6)  # a sequence without problems
    assert main(["audit", str(dirty), "--json", str(tmp_path / "a.json")]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[1]: line for line in out.splitlines() if line.startswith("| ")}
    assert sorted(rows) == ["Sequence", "TOTAL", "car_1", "car_2", "clean_1"]
    assert rows["clean_1"].split("|")[-2].strip() == "ok"
    assert "1 NaN row" in rows["car_1"] and "1 missing image" in rows["car_2"]
    assert "2 seq. with problems" in out
    data = json.loads((tmp_path / "a.json").read_text())
    assert sorted(data["sequences"]) == ["car_1", "car_2", "clean_1"]
    assert data["sequences"]["clean_1"]["ok"] and data["sequences"]["clean_1"]["problems"] == []
    assert "1 unreadable image" in data["sequences"]["car_2"]["problems"]
    assert main(["audit", str(dirty), "--problems-only", "--json", str(tmp_path / "b.json")]) == 0
    out = capsys.readouterr().out
    assert "| car_1" in out and "| clean_1" not in out
    assert sorted(json.loads((tmp_path / "b.json").read_text())["sequences"]) == ["car_1", "car_2", "clean_1"]
