"""The path policy (nighttrack.paths) and the atomic writers that use it: hostile names refused, writes
kept inside their root, long legal names written, outputs never replacing what the project did not write."""

from __future__ import annotations

import os

import pytest

from nighttrack.errors import InputContractError
from nighttrack.io import atomic_dir, atomic_write_text, make_temp_dir
from nighttrack.paths import (
    MAX_NAME_BYTES,
    check_name,
    check_not_input,
    check_replaceable,
    inside,
    name_problem,
    temp_prefix,
)

HOSTILE = ["../../../X", "/tmp/VICTIM", "..", ".", "", "a/b", "a\\b", "nul\0byte", "new\nline", ".hidden"]


@pytest.mark.parametrize("name", HOSTILE)
def test_hostile_names_are_refused_with_one_line(name):
    with pytest.raises(InputContractError) as info:
        check_name(name, "sequence name")
    message = str(info.value)
    assert message.startswith("sequence name ") and "not usable as a file name" in message
    assert "\n" not in message and "\0" not in message


def test_normal_and_long_names_pass_and_too_long_is_refused():
    for name in ("car1", "SiamRPN++_DCE", "bike 3", "nuit-été", "x" * 245, "é" * (MAX_NAME_BYTES // 2)):
        assert check_name(name, "name") == name
    assert "bytes long" in name_problem("x" * (MAX_NAME_BYTES + 1))
    assert "bytes long" in name_problem("é" * (MAX_NAME_BYTES // 2 + 1))  # counted in UTF-8 bytes
    long = "a" * 300
    with pytest.raises(InputContractError) as info:
        check_name(long, "run name")
    assert len(str(info.value)) < 200 and "300 characters" in str(info.value)  # the name is cut


def test_temp_prefix_is_bounded_at_a_character_boundary():
    assert temp_prefix("car") == ".car."
    assert len(temp_prefix("x" * 245).encode()) <= 66
    assert temp_prefix("é" * 100).encode().decode() == temp_prefix("é" * 100)


def test_atomic_write_with_a_245_character_name(tmp_path):
    # the file name itself is legal (249 bytes); its temporary name must stay under 255 bytes too
    path = atomic_write_text(tmp_path / ("x" * 245 + ".txt"), "1,2,3,4\n")
    assert path.read_text() == "1,2,3,4\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]
    folder = make_temp_dir(tmp_path, "." + "y" * 250 + ".")
    assert folder.is_dir() and len(folder.name.encode()) < 255


def test_inside_refuses_a_symlink_out_of_the_root(tmp_path):
    root, elsewhere = tmp_path / "results", tmp_path / "elsewhere"
    root.mkdir()
    elsewhere.mkdir()
    assert inside(root, root / "bench" / "run" / "seq.txt") == root / "bench" / "run" / "seq.txt"
    (root / "bench").symlink_to(elsewhere)
    with pytest.raises(InputContractError, match="outside"):
        inside(root, root / "bench" / "seq.txt")
    with pytest.raises(InputContractError, match="outside"):
        inside(root, root / ".." / "x.txt")


def test_atomic_dir_never_replaces_the_current_folder_and_builds_beside(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / "mine.txt").write_text("keep me")
    monkeypatch.chdir(work)
    for target in (".", "..", str(work), "/"):
        with pytest.raises(InputContractError, match="current folder"):
            with atomic_dir(target):
                raise AssertionError("never reached")
    assert (work / "mine.txt").read_text() == "keep me" and sorted(os.listdir(work)) == ["mine.txt"]
    seen = {}
    with atomic_dir(work / "out") as tmp:
        seen["parent"] = tmp.parent
        (tmp / "a.txt").write_text("a")
    assert seen["parent"] == work and (work / "out" / "a.txt").read_text() == "a"
    assert sorted(os.listdir(work)) == ["mine.txt", "out"]  # nothing left beside


def test_check_replaceable_needs_the_marker_and_nothing_else(tmp_path):
    folder = tmp_path / "bench"
    check_replaceable(folder, "synthdark.json", ["data_seq"])  # missing: fine
    folder.mkdir()
    check_replaceable(folder, "synthdark.json", ["data_seq"])  # empty: fine
    (folder / "thesis.tex").write_text("mine")
    with pytest.raises(InputContractError, match="no synthdark.json"):
        check_replaceable(folder, "synthdark.json", ["data_seq"])
    (folder / "synthdark.json").write_text("{}")
    with pytest.raises(InputContractError, match="thesis.tex"):
        check_replaceable(folder, "synthdark.json", ["data_seq"])
    (folder / "thesis.tex").unlink()
    (folder / "data_seq").mkdir()
    check_replaceable(folder, "synthdark.json", ["data_seq"])


def test_check_not_input(tmp_path):
    src = tmp_path / "frames"
    src.mkdir()
    (src / "a.png").write_bytes(b"")
    for dst in (src, src / "out", tmp_path / "frames" / "." / "sub" / "deeper"):
        with pytest.raises(InputContractError, match="inputs are never overwritten"):
            check_not_input(src, dst)
    with pytest.raises(InputContractError):
        check_not_input(src / "a.png", tmp_path / "frames" / "a.png")
    check_not_input(src, tmp_path / "enhanced")
    check_not_input(src / "a.png", src / "b.png")
