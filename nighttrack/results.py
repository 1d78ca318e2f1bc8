"""Tracker results files in the pysot layout: ``<results>/<benchmark>/<tracker>/<sequence>.txt``.

Each file holds one ``x,y,w,h`` line per frame, frame 0 included, boxes in pixels, 0-based; an optional
``<sequence>_time.txt`` beside it holds one time in seconds per frame. Reading accepts the pysot,
pytracking and got10k writers (comma, tab or whitespace; ``nan``; integer or float). got10k's
``times/<sequence>_time.txt`` sub-folder is also found.

The format lives in the kernel because both sides use it: the runner writes these files and the
benchmarks plug-in scores them (``nighttrack.benchmarks`` re-exports the public names).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from .boxfile import format_boxes, read_box_file, read_number_file
from .errors import InputContractError, MissingDataError
from .io import atomic_write_text

log = logging.getLogger(__name__)

#: Suffix of per-frame time files.
TIME_SUFFIX = "_time"


def result_path(
    results_root: str | os.PathLike, benchmark_name: str, tracker_name: str, sequence_name: str
) -> Path:
    """``<results_root>/<benchmark_name>/<tracker_name>/<sequence_name>.txt``."""
    return Path(results_root) / benchmark_name / tracker_name / f"{sequence_name}.txt"


def time_path(
    results_root: str | os.PathLike, benchmark_name: str, tracker_name: str, sequence_name: str
) -> Path:
    """``<results_root>/<benchmark_name>/<tracker_name>/<sequence_name>_time.txt``."""
    return Path(results_root) / benchmark_name / tracker_name / f"{sequence_name}{TIME_SUFFIX}.txt"


def read_results(path: str | os.PathLike) -> np.ndarray:
    """Read one results file as an N x 4 float64 array of (x, y, w, h) boxes (NaN kept).

    Raises:
        MissingDataError: no such file.
        DataFormatError: a malformed line; the message names the file and the line.
    """
    return read_box_file(path, what="results")


def read_times(results_file: str | os.PathLike) -> np.ndarray | None:
    """Per-frame times (seconds) for a results file, or ``None`` when no time file exists.

    Looks for ``<seq>_time.txt`` beside the results file, then got10k's ``times/<seq>_time.txt``.
    """
    results_file = Path(results_file)
    stem = results_file.stem
    for candidate in (
        results_file.with_name(f"{stem}{TIME_SUFFIX}.txt"),
        results_file.parent / "times" / f"{stem}{TIME_SUFFIX}.txt",
    ):
        if candidate.is_file():
            return read_number_file(candidate, what="times")
    return None


def write_results(
    results_root: str | os.PathLike,
    benchmark_name: str,
    tracker_name: str,
    sequence_name: str,
    boxes: np.ndarray,
    times: np.ndarray | None = None,
) -> Path:
    """Write one sequence's boxes (and optional per-frame times) atomically in the pysot layout.

    Args:
        results_root: root folder of all results.
        benchmark_name, tracker_name, sequence_name: the three path parts.
        boxes: N x 4 (x, y, w, h) in pixels, frame 0 included; written at full float precision.
        times: optional N per-frame times in seconds, written to ``<sequence>_time.txt``.

    Returns:
        The path of the results file.
    """
    boxes = np.asarray(boxes, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4:
        raise InputContractError(f"write_results: expected N x 4 boxes (x, y, w, h), got {boxes.shape}")
    path = result_path(results_root, benchmark_name, tracker_name, sequence_name)
    if times is not None:
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        if len(times) != len(boxes):
            raise InputContractError(
                f"write_results: {len(times)} times for {len(boxes)} boxes ({sequence_name})"
            )
        atomic_write_text(
            time_path(results_root, benchmark_name, tracker_name, sequence_name),
            "".join(f"{float(t)!r}\n" for t in times),
        )
    atomic_write_text(path, format_boxes(boxes))
    return path


def tracker_dir(results_root: str | os.PathLike, benchmark_name: str, tracker_name: str) -> Path:
    """The folder of one tracker's results; also accepts ``results_root`` = the benchmark folder."""
    root = Path(results_root)
    for candidate in (root / benchmark_name / tracker_name, root / tracker_name):
        if candidate.is_dir():
            return candidate
    raise MissingDataError(
        f"{root / benchmark_name / tracker_name}: no results folder for tracker '{tracker_name}'"
    )


def list_trackers(results_root: str | os.PathLike, benchmark_name: str) -> list[str]:
    """Tracker names (sub-folders holding at least one ``.txt``) under ``<results_root>/<benchmark_name>``.

    When ``<results_root>/<benchmark_name>`` does not exist, ``results_root`` itself is taken as the
    benchmark's results folder (so both ``--results results`` and ``--results results/UAVDark135`` work).
    Folders whose names start with ``.`` or ``_`` (e.g. ``_reports``) are not trackers.
    """
    root = Path(results_root)
    if not root.is_dir():
        raise MissingDataError(f"{root}: results folder not found")
    base = root / benchmark_name if (root / benchmark_name).is_dir() else root
    names = sorted(
        p.name for p in base.iterdir() if p.is_dir() and p.name[0] not in "._" and any(p.glob("*.txt"))
    )
    if not names:
        raise MissingDataError(f"{base}: no tracker folders with .txt results")
    return names


def list_result_sequences(folder: str | os.PathLike) -> list[str]:
    """Sequence names with a results file in one tracker folder (time files excluded)."""
    return sorted(
        p.stem for p in Path(folder).glob("*.txt") if p.is_file() and not p.stem.endswith(TIME_SUFFIX)
    )
