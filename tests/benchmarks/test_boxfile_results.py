"""Box files and results files: separators, NaN, integers, bad lines, the pysot layout."""

from __future__ import annotations

import numpy as np
import pytest
from nighttrack.benchmarks import read_results, read_times, result_path, time_path, write_results

from nighttrack.boxfile import parse_boxes, read_number_file
from nighttrack.errors import DataFormatError, InputContractError, MissingDataError

EXPECTED = np.array([[1.0, 2.5, 3.0, 4.0], [np.nan, np.nan, np.nan, np.nan], [5.0, 6.0, 7.25, 8.0]])


@pytest.mark.parametrize(
    "text",
    [
        "1,2.5,3,4\nnan,nan,nan,nan\n5,6,7.25,8\n",  # pysot
        "1\t2.5\t3\t4\nNaN\tNaN\tNaN\tNaN\n5\t6\t7.25\t8\n",  # pytracking (tab)
        "1 2.5 3 4\nNaN NaN NaN NaN\n5   6 7.25 8\n\n\n",  # whitespace, trailing blank lines
        "1, 2.5, 3, 4\r\nnan, nan, nan, nan\r\n5, 6, 7.25, 8",  # comma + space, CRLF, no final newline
        "1,2.5,3,4\nNaN\tNaN\tNaN\tNaN\n5 6 7.25 8\n",  # mixed separators (slow path)
    ],
    ids=["comma", "tab", "space", "comma-space-crlf", "mixed"],
)
def test_separators_and_nan(text):
    np.testing.assert_array_equal(parse_boxes(text, "f.txt"), EXPECTED)


def test_integer_fields_and_empty():
    assert parse_boxes("1\t2\t3\t4\n").dtype == np.float64
    assert parse_boxes("").shape == (0, 4)


@pytest.mark.parametrize(
    "text, line, what",
    [
        ("1,2,3,4\n1,2,3\n", 2, "expected 4 fields"),
        ("1,2,3,4\n1,2,3,4\n1,2,x,4\n", 3, "non-numeric"),
        ("1,2,3,4\n\n1,2,3,4\n", 2, "expected 4 fields"),
        ("1,2,3,4,5\n", 1, "got 5"),
    ],
)
def test_bad_lines_name_file_and_line(text, line, what):
    with pytest.raises(DataFormatError, match=rf"^bad\.txt:{line}: .*{what}"):
        parse_boxes(text, "bad.txt")


def test_write_read_roundtrip_full_precision(tmp_path):
    boxes = np.array([[0.1 + 0.2, 1 / 3, 10.0, 20.0], [np.nan] * 4, [1e-7, 2.5, 3.0, 4.0]])
    times = np.array([0.01, 0.02, 1 / 7])
    path = write_results(tmp_path, "Bench", "trk", "seq1", boxes, times)
    assert path == result_path(tmp_path, "Bench", "trk", "seq1") == tmp_path / "Bench" / "trk" / "seq1.txt"
    assert path.read_text().splitlines()[0] == "0.30000000000000004,0.3333333333333333,10.0,20.0"
    np.testing.assert_array_equal(read_results(path), boxes)
    assert time_path(tmp_path, "Bench", "trk", "seq1").is_file()
    np.testing.assert_array_equal(read_times(path), times)
    assert not list(path.parent.glob(".*.tmp"))  # atomic writes leave no temporary file


def test_read_times_got10k_folder_and_absent(tmp_path):
    res = tmp_path / "seq.txt"
    res.write_text("1,2,3,4\n")
    assert read_times(res) is None
    (tmp_path / "times").mkdir()
    (tmp_path / "times" / "seq_time.txt").write_text("0.5\n0.25\n")
    np.testing.assert_array_equal(read_times(res), [0.5, 0.25])
    (tmp_path / "times" / "seq_time.txt").write_text("0.5\nfast\n")
    with pytest.raises(DataFormatError, match="seq_time.txt:2"):
        read_number_file(tmp_path / "times" / "seq_time.txt")


def test_write_results_rejects_bad_shapes(tmp_path):
    with pytest.raises(InputContractError, match="N x 4"):
        write_results(tmp_path, "B", "t", "s", np.zeros((3, 3)))
    with pytest.raises(InputContractError, match="2 times for 3 boxes"):
        write_results(tmp_path, "B", "t", "s", np.zeros((3, 4)), times=[1.0, 2.0])


def test_missing_results_file(tmp_path):
    with pytest.raises(MissingDataError, match="nope.txt: results file not found"):
        read_results(tmp_path / "nope.txt")
