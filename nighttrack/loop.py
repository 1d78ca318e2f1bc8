"""The frame loop: one tracker over one sequence, timed (OPE), with seeded generators.

* :func:`run_sequence`: one sequence, frame by frame; frame 0 is the initialisation (its box is the
  ground truth, as pysot writes it); per-frame times cover only the tracker call (frame reading is not
  timed), in seconds.
* :func:`run_guarded`: the same with the global random generators seeded from the sequence name, any
  exception turned into the outcome's one-line error (what the executors run).
"""

from __future__ import annotations

import logging
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .checks import check_box
from .errors import InputContractError, NightTrackError, shorten_message
from .types import Tracker, TrackSequence

log = logging.getLogger(__name__)

#: How often (in frames) a worker reports progress to the parent's progress bar.
PROGRESS_EVERY = 10


@dataclass
class SequenceOutcome:
    """What running one sequence gave.

    Attributes:
        name: sequence name.
        boxes: N x 4 float64 (x, y, w, h) per frame, pixels, 0-based; ``None`` when it failed.
        times: N float64 seconds per frame (tracker call only); ``None`` when it failed.
        error: one-line message when the sequence failed, else ``None``.
    """

    name: str
    boxes: np.ndarray | None = None
    times: np.ndarray | None = None
    error: str | None = None


def sequence_seed(name: str, seed: int = 0) -> int:
    """A seed for the global random generators derived from the sequence name (order-independent)."""
    return (zlib.crc32(name.encode("utf-8")) + int(seed)) % (2**31)


def one_line(exc: BaseException) -> str:
    """An exception as one line: nighttrack's own message, or ``Type: first line`` for the others."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, NightTrackError):
        return shorten_message(text or type(exc).__name__)
    return shorten_message(f"{type(exc).__name__}: {text}" if text else type(exc).__name__)


def run_sequence(
    tracker: Tracker,
    sequence: TrackSequence,
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Track one sequence with OPE: initialise on frame 0's ground truth, track every later frame.

    Args:
        tracker: anything with ``init(frame, box)`` and ``track(frame) -> TrackResult``.
        sequence: the sequence; frames are read lazily (H x W x 3 uint8 BGR).
        progress: called with the number of frames done since its last call (for progress bars).

    Returns:
        ``(boxes, times)``: N x 4 float64 boxes (x, y, w, h, pixels, 0-based; row 0 is the initial box)
        and N float64 seconds per frame (the tracker's ``init``/``track`` call only).

    Raises:
        InputContractError: an empty sequence or an invalid first box.
        DataFormatError / MissingDataError: a frame that cannot be read (names the file).
    """
    n = len(sequence)
    if n == 0:
        raise InputContractError(f"sequence {sequence.name}: no frames")
    gt = np.asarray(sequence.groundtruth, dtype=np.float64)
    if gt.ndim != 2 or gt.shape[1] != 4 or len(gt) == 0:
        raise InputContractError(f"sequence {sequence.name}: ground truth must be N x 4, got {gt.shape}")
    boxes = np.empty((n, 4), dtype=np.float64)
    times = np.empty(n, dtype=np.float64)
    pending = 0
    for i in range(n):
        frame = sequence.frame(i)
        if i == 0:
            init_box = check_box(gt[0], frame.shape, name=f"sequence {sequence.name}: first box")
            tic = time.perf_counter()
            tracker.init(frame, init_box)
            times[0] = time.perf_counter() - tic
            boxes[0] = init_box
        else:
            tic = time.perf_counter()
            result = tracker.track(frame)
            times[i] = time.perf_counter() - tic
            boxes[i] = np.asarray(result.box, dtype=np.float64)
        pending += 1
        if progress is not None and (pending >= PROGRESS_EVERY or i == n - 1):
            progress(pending)
            pending = 0
    return boxes, times


def run_guarded(
    tracker: Tracker, sequence: TrackSequence, seed: int, progress: Callable[[int], None] | None = None
) -> SequenceOutcome:
    """Run one sequence with seeded generators; any exception becomes the outcome's error."""
    from .inference import seed_everything

    seed_everything(sequence_seed(sequence.name, seed))
    try:
        boxes, times = run_sequence(tracker, sequence, progress)
    except Exception as exc:  # noqa: BLE001 - one bad sequence must not stop the others
        log.debug("sequence %s failed", sequence.name, exc_info=True)
        return SequenceOutcome(sequence.name, error=one_line(exc))
    return SequenceOutcome(sequence.name, boxes, times)
