"""Tracker results files in the pysot layout: ``<results>/<benchmark>/<tracker>/<sequence>.txt``.

Each file holds one ``x,y,w,h`` line per frame, frame 0 included, boxes in pixels, 0-based; an optional
``times/<sequence>_time.txt`` below it holds one time in seconds per frame (got10k's place for them: in a
folder of their own, time files can never be taken for, or overwrite, the results of a sequence named
``<sequence>_time``). Reading accepts the pysot, pytracking and got10k writers (comma, tab or whitespace;
``nan``; integer or float), and ``<sequence>_time.txt`` beside the results in a folder without
``times/`` (pytracking, older nighttrack runs).

The three names are path components: :func:`result_path` and :func:`time_path` refuse names that are not
one file name (:func:`nighttrack.paths.check_name`), and :func:`write_results` refuses a path that
resolves outside ``results_root``.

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
from .paths import check_name, inside

log = logging.getLogger(__name__)

#: Suffix of per-frame time files.
TIME_SUFFIX = "_time"
#: Sub-folder of a tracker folder holding the time files.
TIMES_DIR = "times"


def _run_folder(results_root: str | os.PathLike, benchmark_name: str, tracker_name: str) -> Path:
    check_name(benchmark_name, "benchmark name")
    check_name(tracker_name, "run name")
    return Path(results_root) / benchmark_name / tracker_name


def result_path(
    results_root: str | os.PathLike, benchmark_name: str, tracker_name: str, sequence_name: str
) -> Path:
    """``<results_root>/<benchmark_name>/<tracker_name>/<sequence_name>.txt``.

    Raises:
        InputContractError: a name that is not one file name (:func:`nighttrack.paths.check_name`).
    """
    folder = _run_folder(results_root, benchmark_name, tracker_name)
    return folder / f"{check_name(sequence_name, 'sequence name')}.txt"


def time_path(
    results_root: str | os.PathLike, benchmark_name: str, tracker_name: str, sequence_name: str
) -> Path:
    """``<results_root>/<benchmark_name>/<tracker_name>/times/<sequence_name>_time.txt``.

    Raises:
        InputContractError: a name that is not one file name (:func:`nighttrack.paths.check_name`).
    """
    folder = _run_folder(results_root, benchmark_name, tracker_name)
    return folder / TIMES_DIR / f"{check_name(sequence_name, 'sequence name')}{TIME_SUFFIX}.txt"


def is_time_file(path: str | os.PathLike) -> bool:
    """True when ``path`` (a ``.txt`` directly in a tracker folder) holds times, not a sequence's boxes:
    ``<seq>_time.txt`` beside ``<seq>.txt`` in a folder without ``times/`` (older and pytracking runs).
    In a folder with ``times/``, every ``.txt`` beside it is a sequence's results."""
    path = Path(path)
    stem = path.stem
    if not stem.endswith(TIME_SUFFIX) or (path.parent / TIMES_DIR).is_dir():
        return False
    return (path.parent / f"{stem[: -len(TIME_SUFFIX)]}.txt").is_file()


def read_results(path: str | os.PathLike) -> np.ndarray:
    """Read one results file as an N x 4 float64 array of (x, y, w, h) boxes (NaN kept).

    Raises:
        MissingDataError: no such file.
        DataFormatError: a malformed line; the message names the file and the line.
    """
    return read_box_file(path, what="results")


def read_times(results_file: str | os.PathLike) -> np.ndarray | None:
    """Per-frame times (seconds) for a results file, or ``None`` when no time file exists.

    Looks for ``times/<seq>_time.txt``; in a folder without ``times/``, for ``<seq>_time.txt`` beside.
    """
    candidate = time_file_for(results_file)
    return None if candidate is None else read_number_file(candidate, what="times")


def time_file_for(results_file: str | os.PathLike) -> Path | None:
    """The time file of a results file (see :func:`read_times`), or ``None`` when there is none."""
    results_file = Path(results_file)
    stem, folder = results_file.stem, results_file.parent
    candidate = folder / TIMES_DIR / f"{stem}{TIME_SUFFIX}.txt"
    if not (folder / TIMES_DIR).is_dir():
        candidate = folder / f"{stem}{TIME_SUFFIX}.txt"
    return candidate if candidate.is_file() else None


def _move_legacy_times(folder: Path) -> None:
    """Move ``<seq>_time.txt`` files written beside the results (older runs) into ``times/``, so that a
    folder resumed by this version keeps every sequence's times."""
    legacy = [p for p in sorted(folder.glob(f"*{TIME_SUFFIX}.txt")) if not p.is_symlink() and is_time_file(p)]
    for path in legacy:
        (folder / TIMES_DIR).mkdir(exist_ok=True)
        os.replace(path, folder / TIMES_DIR / path.name)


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
        benchmark_name, tracker_name, sequence_name: the three path parts (each one file name).
        boxes: N x 4 (x, y, w, h) in pixels, frame 0 included; written at full float precision.
        times: optional N per-frame times in seconds, written to ``times/<sequence>_time.txt``.

    Returns:
        The path of the results file.

    Raises:
        InputContractError: a name that is not one file name, a path resolving outside
            ``results_root``, or boxes/times of the wrong shape.
    """
    folder = inside(results_root, _run_folder(results_root, benchmark_name, tracker_name), "results")
    return write_run_files(folder, sequence_name, boxes, times)


def write_run_files(
    folder: str | os.PathLike, sequence_name: str, boxes: np.ndarray, times: np.ndarray | None = None
) -> Path:
    """Write ``<folder>/<sequence_name>.txt`` (and ``<folder>/times/<sequence_name>_time.txt``) atomically:
    :func:`write_results` for a tracker folder given as such (e.g. one being built in a temporary folder).
    Without ``times``, an earlier time file of the sequence is removed (it timed other boxes).

    Raises:
        InputContractError: as :func:`write_results`.
    """
    folder = Path(folder)
    boxes = np.asarray(boxes, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4:
        raise InputContractError(f"write_results: expected N x 4 boxes (x, y, w, h), got {boxes.shape}")
    check_name(sequence_name, "sequence name")
    path = inside(folder, folder / f"{sequence_name}.txt", "results")
    tpath = inside(folder, folder / TIMES_DIR / f"{sequence_name}{TIME_SUFFIX}.txt", "times")
    if times is not None:
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        if len(times) != len(boxes):
            raise InputContractError(
                f"write_results: {len(times)} times for {len(boxes)} boxes ({sequence_name})"
            )
        if folder.is_dir() and not tpath.parent.is_dir():
            _move_legacy_times(folder)
        atomic_write_text(tpath, "".join(f"{float(t)!r}\n" for t in times))
    elif tpath.is_file():
        tpath.unlink()  # it timed the boxes replaced now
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
    """Sequence names with a results file in one tracker folder (time files excluded, see
    :func:`is_time_file`)."""
    return sorted(p.stem for p in Path(folder).glob("*.txt") if p.is_file() and not is_time_file(p))
