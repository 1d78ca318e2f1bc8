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

from .errors import DataFormatError, MissingDataError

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
            raise DataFormatError(
                f"{source}:{i + 1}: expected {columns} fields (x,y,w,h), got {len(fields)}: {line.strip()!r}"
            )
        try:
            rows[i] = [float(f) for f in fields]
        except ValueError:
            raise DataFormatError(f"{source}:{i + 1}: non-numeric field in {line.strip()!r}") from None
    return rows


def read_box_file(path: str | os.PathLike, what: str = "annotation") -> np.ndarray:
    """Read a box file (comma/tab/whitespace separated, NaN allowed) as an N x 4 float64 array.

    Args:
        path: the text file.
        what: what the file is, for the error message (``"annotation"``, ``"results"``).

    Raises:
        MissingDataError: the file does not exist.
        DataFormatError: a malformed line (names the file and line).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise MissingDataError(f"{path}: {what} file not found") from None
    except UnicodeDecodeError:
        raise DataFormatError(f"{path}: {what} file is not text") from None
    return parse_boxes(text, str(path))


def read_number_file(path: str | os.PathLike, what: str = "times") -> np.ndarray:
    """Read one number per line (e.g. per-frame times in seconds) as a 1-D float64 array.

    Lines may also hold several separated numbers (got10k writes one per line); all are read in order.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise MissingDataError(f"{path}: {what} file not found") from None
    values: list[float] = []
    for i, line in enumerate(text.splitlines()):
        if not line.strip():
            continue
        try:
            values.extend(float(f) for f in _split(line.strip()))
        except ValueError:
            raise DataFormatError(f"{path}:{i + 1}: non-numeric value in {line.strip()!r}") from None
    return np.asarray(values, dtype=np.float64)


def format_boxes(boxes: np.ndarray) -> str:
    """pysot-style text: one ``x,y,w,h`` line per row, full float precision (``repr``), ``nan`` kept."""
    return "".join(",".join(repr(float(v)) for v in row) + "\n" for row in boxes)
