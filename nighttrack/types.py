"""Small value types shared by the chain, the trackers, the runner and the benchmarks.

Conventions: frames are H x W x 3 uint8 **BGR** (as ``cv2.imread`` returns); boxes are
``(x, y, w, h)`` floats in pixels, 0-based, x/y the top-left corner.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class TrackResult:
    """What one ``track`` step returns: the box (x, y, w, h in pixels) and a confidence in [0, 1]."""

    box: Box
    score: float


@runtime_checkable
class Tracker(Protocol):
    """A single-object tracker. It does the maths; :mod:`nighttrack.runner` owns loop, timing and files."""

    def init(self, frame: np.ndarray, box: Sequence[float]) -> None:
        """Start on ``frame`` (H x W x 3 uint8 BGR) with the target at ``box`` (x, y, w, h)."""

    def track(self, frame: np.ndarray) -> TrackResult:
        """Locate the target in the next frame."""


@dataclass
class TrackSequence:
    """One benchmark sequence; frames are read lazily.

    Named so as not to shadow :class:`collections.abc.Sequence` (it was ``Sequence``).

    Attributes:
        name: sequence name (the results file is ``<name>.txt``).
        frames: sorted frame paths (they need not start at 1).
        groundtruth: N x 4 float array of (x, y, w, h); rows may be NaN (target absent / unlabelled).
        attributes: attribute name -> bool (e.g. UAVDark135's VC, FM, LR, OCC, IV).
        loader: how to read one frame path; defaults to :func:`nighttrack.io.read_image`.
    """

    name: str
    frames: list[Path]
    groundtruth: np.ndarray
    attributes: dict[str, bool] = field(default_factory=dict)
    loader: Callable[[Path], np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.frames)

    def frame(self, index: int) -> np.ndarray:
        """Frame ``index`` as H x W x 3 uint8 BGR."""
        if self.loader is not None:
            return self.loader(self.frames[index])
        from .io import read_image

        return read_image(self.frames[index])

    @property
    def init_box(self) -> Box:
        """The first frame's ground truth box, (x, y, w, h)."""
        x, y, w, h = (float(v) for v in self.groundtruth[0])
        return (x, y, w, h)
