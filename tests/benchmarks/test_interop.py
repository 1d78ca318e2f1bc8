"""The reference toolkits read our files, and we read theirs (``nighttrack import``).

* got10k 0.1.3's own dataset loader (``DTB70``: ``<seq>/img/*.jpg`` + ``groundtruth_rect.txt``) and its
  own ``ExperimentOTB`` / ``ExperimentUAV123.report`` (results loading with ``np.loadtxt(delimiter=',')``,
  metrics, curves) on our results files give our got10k-otb / got10k-uav numbers (skipped without got10k).
* pysot-toolkit's reader as shared/specs/benchmarks.md §2 describes it (``<results>/<Dataset>/<Tracker>/
  <seq>.txt``, one line per frame with frame 0, split on ``,`` only, ``float`` per field) reads our files.
* pysot, got10k and pytracking results folders (their layouts and separators) imported into ours score
  as the original boxes do.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from nighttrack.benchmarks import evaluate_tracker, load_benchmark, read_results, write_results
from nighttrack.benchmarks.interop import find_runs, match_sequence

from nighttrack.cli import main

from .helpers import make_data_seq, make_gt, write_boxes, write_image

SEQS = {"car_1": 7, "person_2": 9, "bike3": 5}


def _per_sequence_benchmark(root, nan_row=True):
    """OTB / DTB70 layout, which both our loader and got10k's DTB70 loader read."""
    gts = {}
    for k, (name, n) in enumerate(SEQS.items()):
        for i in range(n):
            write_image(root / name / "img" / f"{i + 1:04d}.jpg")
        gt = make_gt(n, seed=k)
        if nan_row and k == 1:
            gt[3] = np.nan
        write_boxes(root / name / "groundtruth_rect.txt", gt)
        gts[name] = gt
    return gts


def _predictions(gts, seed=3):
    rng = np.random.default_rng(seed)
    return {n: gt + rng.normal(0, 3, gt.shape) * [1, 1, 0.5, 0.5] + 1 / 3 for n, gt in gts.items()}


def test_got10k_reads_our_results_and_gets_our_numbers(tmp_path):
    pytest.importorskip("six", reason="got10k needs six (undeclared dependency)")
    otb = pytest.importorskip("got10k.experiments.otb", reason="got10k not installed (pip install got10k)")
    uav = pytest.importorskip("got10k.experiments.uav123")
    from got10k.datasets import DTB70

    root = tmp_path / "tiny"
    gts = _per_sequence_benchmark(root)
    bench = load_benchmark(root)
    results = tmp_path / "results"
    for name, pred in _predictions(gts).items():
        if name == "car_1":
            pred[4] = np.nan  # a NaN prediction: a miss for both
        write_results(results, bench.name, "trk", name, pred, times=np.full(len(pred), 0.02))
    for cls, rule in ((otb.ExperimentOTB, "got10k-otb"), (uav.ExperimentUAV123, "got10k-uav")):
        exp = object.__new__(cls)  # the constructors download datasets (spec §7)
        exp.dataset = DTB70(str(root))
        exp.result_dir = str(results / bench.name)
        exp.report_dir = str(tmp_path / "got10k_reports" / rule)
        exp.nbins_iou, exp.nbins_ce = 21, 51
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            perf = exp.report(["trk"])["trk"]
        ours = evaluate_tracker(bench, results, "trk", rule=rule)
        assert list(exp.dataset.seq_names) == ours.sequences
        assert perf["overall"]["success_score"] == pytest.approx(ours.success_auc, abs=1e-12)
        assert perf["overall"]["precision_score"] == pytest.approx(ours.precision_20, abs=1e-12)
        assert np.allclose(perf["overall"]["success_curve"], ours.success_curve, atol=1e-12)
        assert np.allclose(perf["overall"]["precision_curve"], ours.precision_curve, atol=1e-12)
        for seq, sc in ours.sequence_scores().items():
            assert perf["seq_wise"][seq]["success_score"] == pytest.approx(sc["success_auc"], abs=1e-12)
            assert perf["seq_wise"][seq]["precision_score"] == pytest.approx(sc["precision_20"], abs=1e-12)
        assert (tmp_path / "got10k_reports" / rule / "trk" / "performance.json").is_file()


def pysot_read(path):
    """pysot-toolkit's results reader as the spec states it: ``,`` only, ``float`` of each field."""
    with open(path) as f:
        return [list(map(float, line.strip().split(","))) for line in f.readlines()]


def test_pysot_reader_behaviour_on_our_files(tmp_path):
    gt = make_gt(6)
    boxes = gt + np.array([0.5, 0.5, 0.0, 0.0]) + 1 / 7  # full-precision floats
    boxes[2] = np.nan
    path = write_results(
        tmp_path / "results", "UAVDark135", "SiamRPN++_DCE", "car_1", boxes, np.full(6, 0.01)
    )
    # location: <results>/<Dataset>/<Tracker>/<seq>.txt, the tracker folder found by pysot's eval glob
    assert path == tmp_path / "results" / "UAVDark135" / "SiamRPN++_DCE" / "car_1.txt"
    assert sorted(p.name for p in (tmp_path / "results" / "UAVDark135").glob("SiamRPN++*")) == [
        "SiamRPN++_DCE"
    ]
    text = path.read_text()
    assert "\t" not in text and not text.startswith(("x", "#")) and text.endswith("\n")
    rows = pysot_read(path)
    assert len(rows) == len(gt) and all(len(r) == 4 for r in rows)  # one line per frame, frame 0 included
    got = np.array(rows)
    assert np.array_equal(got, boxes, equal_nan=True)  # bit for bit (repr floats), NaN as 'nan'
    assert np.array_equal(read_results(path), got, equal_nan=True)
    assert (path.parent / "times" / "car_1_time.txt").is_file()  # in a sub-folder: pysot never opens it


def test_match_sequence():
    names = ["car_1", "bike3", "Person"]
    assert match_sequence("car_1", names) == "car_1"
    assert match_sequence("BIKE3", names) == "bike3"
    assert match_sequence("uav_bike3", names) == "bike3" and match_sequence("uav_person", names) == "Person"
    assert match_sequence("boat", names) is None


def _toolkit_folders(tmp_path, preds):
    """The same boxes in pysot, got10k and pytracking folders (their layouts and number formats)."""
    src = tmp_path / "theirs"
    for name, p in preds.items():
        write_boxes(src / "pysot" / "UAVDark135" / "SiamRPN++_DCE" / f"{name}.txt", p.tolist())
        got10k = src / "got10k" / "UAVDark135" / "SiamFC"
        (got10k / "times").mkdir(parents=True, exist_ok=True)
        np.savetxt(got10k / f"{name}.txt", p, fmt="%.3f", delimiter=",")
        np.savetxt(got10k / "times" / f"{name}_time.txt", np.full(len(p), 0.04))
        folder = src / "pytracking" / "dimp" / "dimp50_000"
        folder.mkdir(parents=True, exist_ok=True)
        np.savetxt(folder / f"uav_{name}.txt", np.trunc(p), fmt="%d", delimiter="\t")
        np.savetxt(folder / f"uav_{name}_time.txt", np.full(len(p), 0.025), fmt="%f")
    return src


def test_import_pysot_got10k_pytracking_folders(tmp_path, capsys):
    root = tmp_path / "UAVDark135"
    gts = make_data_seq(root, SEQS)
    bench = load_benchmark(root)
    preds = {n: gt + [1.25, -0.75, 2.0, 1.0] for n, gt in gts.items()}
    src = _toolkit_folders(tmp_path, preds)
    results = tmp_path / "results"
    assert [r.name for r in find_runs("pytracking", src / "pytracking")] == ["dimp_dimp50_000"]
    for toolkit in ("pysot", "got10k", "pytracking"):
        rc = main(["import", "--from", toolkit, str(src / toolkit), "--benchmark", str(root),
                   "--results", str(results), "--prefix", "pub-"])  # fmt: skip
        assert rc == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "pub-dimp_dimp50_000: 3 sequences, 3 with times" in out and "(3 renamed)" in out
    record = json.loads((results / bench.name / "pub-dimp_dimp50_000" / "import.json").read_text())
    assert record["toolkit"] == "pytracking" and record["renamed"]["uav_car_1"] == "car_1"

    truncated = {n: np.trunc(p) for n, p in preds.items()}  # pytracking writes %d
    expected = (("pub-SiamRPN++_DCE", preds, None), ("pub-SiamFC", preds, 25.0),
                ("pub-dimp_dimp50_000", truncated, 40.0))  # fmt: skip
    for run, expect, fps in expected:
        ev = evaluate_tracker(bench, results, run)
        for name in SEQS:
            write_results(tmp_path / "direct", bench.name, run, name, np.round(expect[name], 3))
        direct = evaluate_tracker(bench, tmp_path / "direct", run)
        assert ev.success_auc == pytest.approx(direct.success_auc, abs=1e-12), run
        assert ev.precision_20 == pytest.approx(direct.precision_20, abs=1e-12), run
        assert ev.fps == (None if fps is None else pytest.approx(fps))
    # the imported runs are reported beside ours
    assert main(["report", "--results", str(results), "--benchmark", str(root), "--no-plots"]) == 0
    assert "pub-SiamFC" in capsys.readouterr().out
    # a second import into the same run folder is refused (exit 2, one line)
    rc = main(["import", "--from", "pysot", str(src / "pysot"), "--benchmark", str(root),
               "--results", str(results), "--prefix", "pub-"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "holds results already" in err
    assert main(["import", "--from", "pysot", str(tmp_path / "nope"), "--benchmark", str(root)]) == 2
