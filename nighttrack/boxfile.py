"""Box text files (annotations and tracker results): one ``x, y, w, h`` line per frame.

Accepted, as written by pysot (comma, Python ``str(float)``), pytracking (tab, integers), got10k
(comma, ``%.3f``) and hand-made files (spaces): comma, tab or whitespace separators, ``nan``/``NaN``
tokens, integer or float fields. A malformed line raises :class:`~nighttrack.errors.DataFormatError`
naming the file and the 1-based line number.
"""

from __future__ import annotations

import io
import logging
import os
from pathlib import Path

import numpy as np

from .errors import DataFormatError, quote
from .io import read_input_text

log = logging.getLogger(__name__)

#: Separators tried, in this order, on each line (the first one present wins; else whitespace).
SEPARATORS = (",", "\t", ";")


def _split(line: str) -> list[str]:
    for sep in SEPARATORS:
        if sep in line:
            return [f.strip() for f in line.split(sep)]
    return line.split()


def parse_boxes(text: str, source: str = "<text>", columns: int = 4) -> np.ndarray:
    """Parse box lines into an N x ``columns`` float64 array (NaN kept).

    Args:
        text: file content; trailing blank lines are ignored, a blank line inside is an error.
        source: file name used in error messages.
        columns: fields per line (4 for boxes).

    Returns:
        N x columns float64 array, boxes as (x, y, w, h) in pixels.

    Raises:
        DataFormatError: wrong field count or a non-numeric field, with ``source:line``.
    """
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        return np.zeros((0, columns), dtype=np.float64)
    first = lines[0]
    sep = next((s for s in SEPARATORS if s in first), None)
    try:  # fast path: one separator throughout, numpy's C parser
        arr = np.loadtxt(io.StringIO("\n".join(lines)), delimiter=sep, ndmin=2, dtype=np.float64)
        if arr.shape == (len(lines), columns):
            return arr
    except ValueError:
        pass
    rows = np.empty((len(lines), columns), dtype=np.float64)
    for i, line in enumerate(lines):
        fields = _split(line.strip())
        if len(fields) != columns:
            got = f"got {len(fields)}: {quote(line.strip())}"
            raise DataFormatError(f"{source}:{i + 1}: expected {columns} fields (x,y,w,h), {got}")
        try:
            rows[i] = [float(f) for f in fields]
        except ValueError:
            raise DataFormatError(f"{source}:{i + 1}: non-numeric field in {quote(line.strip())}") from None
    return rows


def check_no_infinity(boxes: np.ndarray, source: str) -> np.ndarray:
    """Refuse ``inf``/``-inf`` in an annotation (NaN is a frame without a box; infinity is no box at all,
    and every rule would score it as a valid row): the first one is an error naming file and line."""
    bad = np.isinf(boxes).any(axis=1)
    if bad.any():
        line = int(np.argmax(bad))
        raise DataFormatError(
            f"{source}:{line + 1}: infinite value in {', '.join(map(str, boxes[line]))} "
            f"({int(bad.sum())} such rows); write nan for a frame without a box"
        )
    return boxes


def read_box_file(path: str | os.PathLike, what: str = "annotation") -> np.ndarray:
    """Read a box file (comma/tab/whitespace separated, NaN allowed) as an N x 4 float64 array.

    Args:
        path: the text file.
        what: what the file is, for the error message (``"annotation"``, ``"results"``).

    An annotation may hold NaN rows but no infinite value (:func:`check_no_infinity`); results may (a
    tracker's infinite box scores as a miss).

    Raises:
        MissingDataError: the file does not exist.
        DataFormatError: not a regular file of a sane size (:func:`nighttrack.io.read_input_text`), not
            text, or a malformed line (names the file and line).
    """
    path = Path(path)
    boxes = parse_boxes(read_input_text(path, f"{what} file"), str(path))
    return check_no_infinity(boxes, str(path)) if what == "annotation" else boxes


def read_number_file(path: str | os.PathLike, what: str = "times") -> np.ndarray:
    """Read one number per line (e.g. per-frame times in seconds) as a 1-D float64 array.

    Lines may also hold several separated numbers (got10k writes one per line); all are read in order.
    """
    path = Path(path)
    text = read_input_text(path, f"{what} file")
    values: list[float] = []
    for i, line in enumerate(text.splitlines()):
        if not line.strip():
            continue
        try:
            values.extend(float(f) for f in _split(line.strip()))
        except ValueError:
            raise DataFormatError(f"{path}:{i + 1}: non-numeric value in {quote(line.strip())}") from None
    return np.asarray(values, dtype=np.float64)


def format_boxes(boxes: np.ndarray) -> str:
    """pysot-style text: one ``x,y,w,h`` line per row, full float precision (``repr``), ``nan`` kept."""
    return "".join(",".join(repr(float(v)) for v in row) + "\n" for row in boxes)
