"""pysot's anchors (trackers.md §3.2): base shapes from ratios/scales, tiled over the score grid.

Rows are (cx, cy, w, h) in search-patch px relative to the patch centre, ordered (anchor, row, col).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def base_anchors(stride: int, ratios: Sequence[float], scales: Sequence[float]) -> np.ndarray:
    """A x 4 (w, h) float32: ws = int(sqrt(stride^2 / r)), hs = int(ws * r), times each scale."""
    out = []
    area = stride * stride
    for r in ratios:
        ws = int(math.sqrt(area / r))
        hs = int(ws * r)
        for s in scales:
            out.append((ws * s, hs * s))
    return np.asarray(out, np.float32)


def grid_anchors(
    score_size: int, stride: int, ratios: Sequence[float], scales: Sequence[float]
) -> np.ndarray:
    """(A * S * S) x 4 float32 (cx, cy, w, h); centres at -(S // 2) * stride + stride * k."""
    shapes = base_anchors(stride, ratios, scales)
    offsets = (np.arange(score_size) * stride - (score_size // 2) * stride).astype(np.float32)
    yy, xx = np.meshgrid(offsets, offsets, indexing="ij")
    a = len(shapes)
    out = np.empty((a, score_size * score_size, 4), np.float32)
    out[:, :, 0] = xx.reshape(-1)
    out[:, :, 1] = yy.reshape(-1)
    out[:, :, 2] = shapes[:, 0:1]
    out[:, :, 3] = shapes[:, 1:2]
    return out.reshape(-1, 4)


def hann_window(score_size: int, anchor_num: int = 1) -> np.ndarray:
    """Outer product of two Hann windows (edges 0), flattened and tiled ``anchor_num`` times (float64)."""
    h = np.hanning(score_size)
    return np.tile(np.outer(h, h).reshape(-1), anchor_num)
