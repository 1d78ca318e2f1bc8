"""``nighttrack import`` with hostile input: names that are not one file name, symbolic links out of the
folder, and a failure half-way, which leaves nothing behind so that the retry goes through."""

from __future__ import annotations

import pytest

from nighttrack.cli import main

from .helpers import make_data_seq, write_boxes

SEQS = {"car_1": 4, "bike3": 3}


def _setup(tmp_path):
    root = tmp_path / "UAVDark135"
    gts = make_data_seq(root, SEQS)
    src = tmp_path / "theirs" / "UAVDark135"
    for run in ("SiamA", "SiamB"):
        for name, gt in gts.items():
            write_boxes(src / run / f"{name}.txt", (gt + 1).tolist())
    return root, src, tmp_path / "deep" / "results"


def _import(capsys, src, root, results, *extra):
    rc = main(["import", "--from", "pysot", str(src), "--benchmark", str(root), "--results", str(results),
               *extra])  # fmt: skip
    out = capsys.readouterr()
    return rc, out.out, out.err.strip().splitlines()


def _txt_outside(tmp_path, results):
    keep = (tmp_path / "UAVDark135", tmp_path / "theirs", results)
    return [p for p in tmp_path.rglob("*.txt") if not any(k in p.parents for k in keep)]


@pytest.mark.parametrize(
    "extra", [["--prefix", "../../"], ["--prefix", "ABS/"], ["--name", "../.."], ["--name", "ABS/VICTIM"]]
)
def test_import_names_that_are_not_one_file_name_are_refused(tmp_path, capsys, extra):
    # an absolute name points inside tmp_path, so a regression cannot write outside the test's folder
    extra = [v.replace("ABS", str(tmp_path / "abs")) for v in extra]
    root, src, results = _setup(tmp_path)
    if extra[0] == "--name":
        src = src / "SiamA"  # --name needs one run
    rc, _, err = _import(capsys, src, root, results, *extra)
    assert rc == 2 and len(err) == 1 and "not usable as a file name" in err[0]
    assert not results.exists() and _txt_outside(tmp_path, results) == []


def test_import_does_not_follow_a_symlink_out_of_its_folder(tmp_path, capsys):
    root, src, results = _setup(tmp_path)
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET first line\nTOPSECRET second line\n")
    (src / "SiamA" / "car_1.txt").unlink()
    (src / "SiamA" / "car_1.txt").symlink_to(secret)
    rc, _, err = _import(capsys, src, root, results)
    assert rc == 2 and len(err) == 1 and "symbolic link" in err[0] and "car_1.txt" in err[0]
    assert "TOPSECRET" not in err[0]
    assert not results.exists()
    # a linked folder out of the source is not visited either
    (src / "SiamA" / "car_1.txt").unlink()
    (tmp_path / "outside_run").mkdir()
    write_boxes(tmp_path / "outside_run" / "car_1.txt", [[1, 2, 3, 4]])
    (src / "Linked").symlink_to(tmp_path / "outside_run")
    rc, _, err = _import(capsys, src, root, results)
    assert rc == 2 and "symbolic link" in err[0] and "Linked" in err[0]


def test_a_failed_import_leaves_nothing_and_the_retry_goes_through(tmp_path, capsys):
    root, src, results = _setup(tmp_path)
    bad = src / "SiamB" / "bike3.txt"
    good = bad.read_text()
    bad.write_text("1,2,3,4\nnot,a,box,row\n")
    rc, _, err = _import(capsys, src, root, results, "--prefix", "pub-")
    assert rc == 2 and len(err) == 1 and "bike3.txt:2" in err[0]
    bench = results / "UAVDark135"
    assert not bench.exists() or list(bench.iterdir()) == []  # neither SiamA nor a temporary folder
    bad.write_text(good)
    rc, out, err = _import(capsys, src, root, results, "--prefix", "pub-")
    assert rc == 0, err
    assert sorted(p.name for p in bench.iterdir()) == ["pub-SiamA", "pub-SiamB"]
    assert sorted(p.name for p in (bench / "pub-SiamB").glob("*.txt")) == ["bike3.txt", "car_1.txt"]


def test_import_overwrite_replaces_only_a_folder_of_results(tmp_path, capsys):
    root, src, results = _setup(tmp_path)
    src = src / "SiamA"
    assert _import(capsys, src, root, results, "--name", "pub")[0] == 0
    run = results / "UAVDark135" / "pub"
    assert _import(capsys, src, root, results, "--name", "pub", "--overwrite")[0] == 0
    (run / "notes.md").write_text("mine")
    rc, _, err = _import(capsys, src, root, results, "--name", "pub", "--overwrite")
    assert rc == 2 and len(err) == 1 and "notes.md" in err[0]
    assert (run / "notes.md").read_text() == "mine" and (run / "car_1.txt").is_file()


def test_find_runs_keeps_names_with_dots_and_names_ending_in_time(tmp_path):
    from nighttrack.benchmarks.interop import find_runs

    run = tmp_path / "theirs" / "Siam"
    for name in ("car.1", "night_time", "bike"):
        write_boxes(run / f"{name}.txt", [[1, 2, 3, 4]])
    write_boxes(run / "bike_time.txt", [[0.5]])  # bike's times, beside (pytracking's place)
    (found,) = find_runs("pysot", tmp_path / "theirs")
    assert sorted(found.files) == ["bike", "car.1", "night_time"] and sorted(found.times) == ["bike"]
