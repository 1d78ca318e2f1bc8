"""The crop shared by every Siamese tracker (pysot ``get_subwindow``, trackers.md §3.1).

A square window of ``original_size`` px centred at ``center`` (pixel-centre coordinates, i.e.
x + (w - 1) / 2 for a box) is cut from an H x W x 3 uint8 BGR frame; parts outside the frame are the
average colour; the window is resized (bilinear) to ``model_size``. The result equals pysot's padded
canvas crop without copying the whole frame.

In the kernel because the trackers and the stage tiles (:mod:`nighttrack.stage_tiles`, which show the
crop a tracker sees) both cut it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def context_size(w: float, h: float, context_amount: float) -> float:
    """sqrt((w + p)(h + p)) with p = context_amount * (w + h): the template context side in px."""
    p = context_amount * (w + h)
    return math.sqrt((w + p) * (h + p))


def pad_colour(frame: np.ndarray, official: bool = False) -> np.ndarray:
    """Per-channel mean of the frame (BGR), as stored for padding.

    ``official=True`` reproduces the uint8-canvas quirk ``avg_truncate`` (trackers.md §3.1): the mean is
    truncated towards zero when written into the uint8 canvas; the default rounds it to nearest.
    """
    mean = frame.reshape(-1, frame.shape[2]).mean(axis=0)
    return np.floor(mean) if official else np.floor(mean + 0.5)


def crop_window(center: Sequence[float], original_size: int) -> tuple[int, int, int, int]:
    """Integer window (xmin, ymin, xmax, ymax), inclusive, of side ``original_size`` around ``center``."""
    c = (original_size + 1) / 2
    xmin = math.floor(center[0] - c + 0.5)
    ymin = math.floor(center[1] - c + 0.5)
    return xmin, ymin, xmin + original_size - 1, ymin + original_size - 1


def get_subwindow(
    frame: np.ndarray,
    center: Sequence[float],
    model_size: int,
    original_size: int,
    pad_value: np.ndarray,
) -> np.ndarray:
    """Crop a ``model_size`` x ``model_size`` x 3 uint8 BGR patch.

    Args:
        frame: H x W x 3 uint8 BGR.
        center: (cx, cy) in px, pixel-centre coordinates.
        model_size: output side in px (127, 255, 287).
        original_size: window side in px in the frame (>= 1).
        pad_value: 3 BGR values (0-255) for the outside (see :func:`pad_colour`).
    """
    original_size = max(1, int(original_size))
    height, width = frame.shape[:2]
    xmin, ymin, xmax, ymax = crop_window(center, original_size)
    x0, y0 = max(xmin, 0), max(ymin, 0)
    x1, y1 = min(xmax, width - 1), min(ymax, height - 1)
    if x0 == xmin and y0 == ymin and x1 == xmax and y1 == ymax:
        patch = frame[ymin : ymax + 1, xmin : xmax + 1]
    else:
        patch = np.empty((original_size, original_size, 3), np.uint8)
        patch[...] = np.asarray(pad_value, np.float64).astype(np.uint8)
        if x1 >= x0 and y1 >= y0:
            patch[y0 - ymin : y1 - ymin + 1, x0 - xmin : x1 - xmin + 1] = frame[y0 : y1 + 1, x0 : x1 + 1]
    if original_size != model_size:
        import cv2

        patch = cv2.resize(np.ascontiguousarray(patch), (model_size, model_size))
    return patch
