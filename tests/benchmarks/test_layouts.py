"""Benchmark readers: every layout, layout detection, attributes, lazy frames, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from nighttrack.benchmarks import BENCHMARKS, detect_layout, kind_of, load_benchmark

from nighttrack.errors import DataFormatError, MissingDataError, UnknownNameError

from .helpers import make_data_seq, make_gt, write_boxes, write_image


def test_uavdark135_layout_a_with_attributes(tmp_path):
    root = tmp_path / "UAVDark135"
    gts = make_data_seq(
        root,
        {"car_10": 3, "car_2": 4, "bike1": 2},
        attributes={"car_10": "1,0,1,0,0", "car_2": "0\t1\t0\t0\t1"},
    )
    b = load_benchmark(root)
    assert (b.name, b.layout, b.kind, b.root) == ("UAVDark135", "data_seq", "UAVDark135", root)
    assert b.names() == ["bike1", "car_10", "car_2"]  # lexicographic, as the official loaders
    assert b.attribute_names == ["VC", "FM", "LR", "OCC", "IV"]
    assert b["car_10"].attributes == {"VC": True, "FM": False, "LR": True, "OCC": False, "IV": False}
    assert b.with_attribute("FM") == ["car_2"]
    assert b["bike1"].attributes == {}
    np.testing.assert_array_equal(b["car_2"].groundtruth, gts["car_2"])
    assert [p.name for p in b["car_2"].frames] == ["00001.jpg", "00002.jpg", "00003.jpg", "00004.jpg"]
    assert b.frames == 9 and len(b) == 3
    frame = b["car_2"].frame(1)  # lazy read
    assert frame.shape == (4, 6, 3) and frame.dtype == np.uint8
    assert b[0].name == "bike1"
    with pytest.raises(UnknownNameError, match="did you mean 'car_2'"):
        b["car_22"]


def test_attribute_file_with_wrong_count(tmp_path):
    root = tmp_path / "UAVDark135"
    make_data_seq(root, {"s1": 2}, attributes={"s1": "1,0,1"})
    with pytest.raises(DataFormatError, match=r"s1\.txt:1: expected 5 attribute flags"):
        load_benchmark(root)


def test_darktrack_six_digits_and_no_attributes(tmp_path):
    root = tmp_path / "DarkTrack2021"
    make_data_seq(root, {"person_9": 3}, digits=6)
    b = load_benchmark(root)
    assert b.kind == "DarkTrack2021" and b.attribute_names == []
    assert b["person_9"].frames[0].name == "000001.jpg"


def test_nat2021_frames_need_not_start_at_one(tmp_path):
    root = tmp_path / "NAT2021"
    make_data_seq(root, {"N04035": 3}, digits=6, start=27)
    b = load_benchmark(root)
    assert [p.name for p in b["N04035"].frames] == ["000027.jpg", "000028.jpg", "000029.jpg"]
    assert kind_of("NAT2021L").name == "NAT2021-L" and kind_of("NAT2021-L").name == "NAT2021-L"
    assert kind_of("UAVDark135_TSP_out").name == "UAVDark135"
    assert kind_of("UAVDark70").name == "UAVDark70"
    assert len(kind_of("nat2021").attributes) == 12
    assert kind_of("my_bench") is None


def test_layout_b_sequences_anno_revise(tmp_path):
    root = tmp_path / "UAVDark135"
    make_data_seq(root, {"group1": 2}, images="Sequences", anno="anno_revise")
    b = load_benchmark(root)
    assert b.layout == "sequences" and b.names() == ["group1"]


def test_layout_c_per_sequence_with_attributes(tmp_path):
    root = tmp_path / "UAVDark135"
    for name, flags in (("girl1", "0,0,1,1,0"), ("house", "1,1,1,1,1")):
        for i in range(3):
            write_image(root / name / "imgs" / f"{i:04d}.jpg")
        write_boxes(root / name / "groundtruth_rect.txt", make_gt(3))
        (root / name / "attributes.txt").write_text(flags + "\n")
        (root / name / "language.txt").write_text("a person\n")
    b = load_benchmark(root)
    assert b.layout == "per_sequence" and b.names() == ["girl1", "house"]
    assert b["girl1"].attributes["OCC"] and not b["girl1"].attributes["VC"]
    assert b.with_attribute("VC") == ["house"]


def test_pysot_json_index_with_bare_nan(tmp_path):
    root = tmp_path / "bench"
    for i in range(3):
        write_image(root / "seqA" / "img" / f"{i + 1:06d}.jpg")
    text = (
        '{"seqA": {"video_dir": "seqA", "init_rect": [1, 2, 3, 4],\n'
        '  "img_names": ["seqA/img/000001.jpg", "seqA/img/000002.jpg", "seqA/img/000003.jpg"],\n'
        '  "gt_rect": [[1, 2, 3, 4], [NaN, NaN, NaN, NaN], [2, 3, 4, 5]], "attr": ["Low Resolution"]},\n'
        ' "seqB": {"video_dir": "seqB", "init_rect": [1, 1, 2, 2], "img_names": ["seqB/1.jpg"],\n'
        '  "gt_rect": [[1, 1, 2, 2]], "attr": ["Occlusion"]}}\n'
    )
    (root / "UAV123.json").write_text(text)
    b = load_benchmark(root / "UAV123.json")
    assert (b.name, b.layout, b.root) == ("UAV123", "pysot_json", root)
    assert np.isnan(b["seqA"].groundtruth[1]).all()
    assert b["seqA"].frames[2] == root / "seqA" / "img" / "000003.jpg"
    assert b.attribute_names == ["Low Resolution", "Occlusion"]
    assert b["seqB"].attributes == {"Low Resolution": False, "Occlusion": True}
    # the folder named like its index is detected too
    (root / "bench.json").write_text(text)
    assert detect_layout(root) == ("pysot_json", root / "bench.json")


def test_pysot_json_errors_name_file_and_line(tmp_path):
    (tmp_path / "x.json").write_text('{"a": {"img_names": [],\n "gt_rect": [[1,2,3]]],}')
    with pytest.raises(DataFormatError, match=r"x\.json:2: invalid JSON index"):
        load_benchmark(tmp_path / "x.json")
    (tmp_path / "y.json").write_text(json.dumps({"a": {"img_names": ["f.jpg"]}}))
    with pytest.raises(DataFormatError, match="sequence 'a': missing key 'gt_rect'"):
        load_benchmark(tmp_path / "y.json")


def test_path_to_data_seq_reads_parent(tmp_path):
    root = tmp_path / "UAVDark70"
    make_data_seq(root, {"s": 2})
    assert load_benchmark(root / "data_seq").name == "UAVDark70"


def test_missing_annotation_and_skip_bad(tmp_path):
    root = tmp_path / "bench"
    make_data_seq(root, {"good": 2, "bad": 2})
    (root / "anno" / "bad.txt").unlink()
    with pytest.raises(MissingDataError, match=r"anno/bad\.txt: annotation file not found"):
        load_benchmark(root)
    b = load_benchmark(root, skip_bad=True)
    assert b.names() == ["good"] and b.kind is None


def test_malformed_annotation_line(tmp_path):
    root = tmp_path / "bench"
    make_data_seq(root, {"s": 3})
    (root / "anno" / "s.txt").write_text("1,2,3,4\n1,2,3,4\n1;2;x;4\n")
    with pytest.raises(DataFormatError, match=r"s\.txt:3: non-numeric"):
        load_benchmark(root)


def test_empty_sequence_folder(tmp_path):
    root = tmp_path / "bench"
    make_data_seq(root, {"s": 2, "t": 2})
    for p in (root / "data_seq" / "t").iterdir():
        p.unlink()
    with pytest.raises(DataFormatError, match=r"data_seq/t: empty sequence \(no images\)"):
        load_benchmark(root)
    assert load_benchmark(root, skip_bad=True).names() == ["s"]


def test_frame_annotation_mismatch_is_only_a_warning(tmp_path, caplog):
    root = tmp_path / "bench"
    make_data_seq(root, {"s": 3})
    write_image(root / "data_seq" / "s" / "00004.jpg")
    b = load_benchmark(root)
    assert len(b["s"]) == 4 and len(b["s"].groundtruth) == 3
    assert "4 frames but 3 annotation lines" in caplog.text


def test_unknown_layout_and_missing_path(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFormatError, match="unknown benchmark layout"):
        load_benchmark(tmp_path / "empty")
    with pytest.raises(MissingDataError, match="benchmark not found"):
        load_benchmark(tmp_path / "absent")
    with pytest.raises(UnknownNameError, match="unknown benchmark 'synthdark-mni'; .*did you mean"):
        load_benchmark("synthdark-mni")
    (tmp_path / "d" / "data_seq").mkdir(parents=True)
    with pytest.raises(MissingDataError, match="annotation folder not found"):
        load_benchmark(tmp_path / "d")


def test_registered_name_resolves_lazily(tmp_path, monkeypatch):
    root = tmp_path / "mini"
    make_data_seq(root, {"s": 2})
    assert "synthdark-mini" in BENCHMARKS
    name = "test-bench-registered"
    monkeypatch.setitem(
        BENCHMARKS._entries, name, type(BENCHMARKS._entries["synthdark-mini"])(name, lambda: root)
    )
    b = load_benchmark(name)
    assert b.name == "mini" and b.names() == ["s"]


def test_name_under_nighttrack_home(tmp_path, monkeypatch):
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path))
    make_data_seq(tmp_path / "benchmarks" / "mybench", {"s": 2})
    assert load_benchmark("mybench").names() == ["s"]


def test_name_under_the_default_nighttrack_home(tmp_path, monkeypatch):
    # without $NIGHTTRACK_HOME the names resolve under its default, ~/.cache/nighttrack, as the weights do
    monkeypatch.delenv("NIGHTTRACK_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    make_data_seq(tmp_path / ".cache" / "nighttrack" / "benchmarks" / "mybench", {"s": 2})
    assert load_benchmark("mybench").names() == ["s"]


def test_declared_attribute_names(tmp_path):
    root = tmp_path / "mybench"
    make_data_seq(root, {"s1": 2, "s2": 2}, attributes={"s1": "1,0", "s2": "0,1"})
    assert load_benchmark(root).attribute_names == ["A0", "A1"]
    (root / "manifest.json").write_text(json.dumps({"generator": "x", "attribute_names": ["DAY", "FOG"]}))
    b = load_benchmark(root)
    assert b.attribute_names == ["DAY", "FOG"] and b.with_attribute("FOG") == ["s2"]
    (root / "attribute_names.txt").write_text("LOW, HIGH\n")
    assert load_benchmark(root).attribute_names == ["LOW", "HIGH"]
    (root / "attribute_names.txt").write_text("ONLY_ONE\n")
    with pytest.raises(DataFormatError, match="expected 1 attribute flags"):
        load_benchmark(root)
