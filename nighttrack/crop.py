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


# -- the region a frame-level tracker looks at ------------------------------------------------------------
def region_rect(
    box: Sequence[float], frame_shape: Sequence[int], padding: float
) -> tuple[int, int, int, int]:
    """The window around ``box`` that a frame-level tracker searches, clipped to the frame.

    The window keeps the box's centre and grows each side by ``padding * sqrt(w h)`` (the rule of
    CSRT's search region, whose ``padding`` is 3), so a tall or wide target keeps its context.

    Args:
        box: (x, y, w, h) px, 0-based.
        frame_shape: (H, W, ...) of the frame.
        padding: context, in units of sqrt(w h), added to w and to h (>= 0).

    Returns:
        ``(x0, y0, x1, y1)`` integer px, x1 / y1 exclusive, inside the frame, at least 1 x 1.
    """
    height, width = int(frame_shape[0]), int(frame_shape[1])
    x, y, w, h = (float(v) for v in box)
    w, h = max(w, 1.0), max(h, 1.0)
    grow = max(float(padding), 0.0) * math.sqrt(w * h)
    cx, cy = x + w / 2, y + h / 2
    half_w, half_h = (w + grow) / 2, (h + grow) / 2
    x0 = min(max(math.floor(cx - half_w), 0), width - 1)
    y0 = min(max(math.floor(cy - half_h), 0), height - 1)
    x1 = max(min(math.ceil(cx + half_w), width), x0 + 1)
    y1 = max(min(math.ceil(cy + half_h), height), y0 + 1)
    return x0, y0, x1, y1


def working_size(width: int, height: int, longer: int) -> tuple[int, int]:
    """``(w, h)`` scaled so the longer side is ``longer`` px (aspect kept, each >= 1); ``longer <= 0``:
    the size as it is (no resize)."""
    if longer <= 0 or max(width, height) == longer:
        return int(width), int(height)
    scale = longer / max(width, height)
    return max(1, round(width * scale)), max(1, round(height * scale))


def process_region(
    frame: np.ndarray,
    rect: Sequence[int],
    longer: int,
    fn,
) -> np.ndarray:
    """``fn`` run on one region of ``frame`` at a working size, pasted back into a copy of the frame.

    The region ``frame[y0:y1, x0:x1]`` is resized (area when shrinking, bilinear when enlarging) so its
    longer side is ``longer`` px (``<= 0``: as it is), given to ``fn``, and the result resized back
    to the region's size and written over it; the rest of the frame is unchanged.

    Args:
        frame: H x W x 3 uint8 BGR (not modified).
        rect: ``(x0, y0, x1, y1)`` px, x1 / y1 exclusive, inside the frame (see :func:`region_rect`).
        longer: working size of ``fn``: its input's longer side in px; ``<= 0``: the region's own size.
        fn: h x w x 3 uint8 BGR -> h x w x 3 uint8 BGR (the same size).

    Returns:
        A new H x W x 3 uint8 BGR frame.
    """
    import cv2

    x0, y0, x1, y1 = (int(v) for v in rect)
    region = np.ascontiguousarray(frame[y0:y1, x0:x1])
    rw, rh = region.shape[1], region.shape[0]
    ww, wh = working_size(rw, rh, longer)
    if (ww, wh) != (rw, rh):
        shrink = ww < rw
        region = cv2.resize(region, (ww, wh), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    out_region = fn(region)
    if out_region.shape[:2] != (wh, ww):
        raise ValueError(f"process_region: fn returned {out_region.shape[:2]}, expected {(wh, ww)}")
    if (ww, wh) != (rw, rh):
        out_region = cv2.resize(out_region, (rw, rh), interpolation=cv2.INTER_LINEAR)
    out = frame.copy()
    out[y0:y1, x0:x1] = out_region
    return out
