"""The ``identity`` tracker: returns the init box on every frame (tests, smoke runs, a lower bound)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nighttrack.checks import check_box, check_frame
from nighttrack.errors import InputContractError
from nighttrack.types import Box, TrackResult


class IdentityTracker:
    """Keeps the first box; score 1.0. Frames are checked like the real trackers' (H x W x 3 uint8)."""

    name = "identity"
    net = None

    def __init__(self) -> None:
        self._box: Box | None = None

    def init(self, frame: np.ndarray, box: Sequence[float]) -> None:
        check_frame(frame)
        self._box = check_box(box, frame.shape, "init box")

    def track(self, frame: np.ndarray) -> TrackResult:
        if self._box is None:
            raise InputContractError("track() called before init()")
        check_frame(frame)
        return TrackResult(self._box, 1.0)
