"""SiamGAT's training targets and losses (the official ``loss_car.py`` of SiamGAT), on the 25 x 25 map of
a 287 search crop.

SiamGAT keeps SiamCAR's losses but labels differently:

* locations (stride * j + offset, stride * i + offset) in search-crop px with ``offset`` 45 (the
  tracker's ``OFFSET``; SiamCAR's trainer uses 32 at 255);
* **positive** when l, r > 0.25 w and t, b > 0.25 h (the central 50 % x 50 % of the target),
  **ignored** (-1) when otherwise l, r > 0.1 w and t, b > 0.1 h (the rest of the central 80 %),
  negative (0) everywhere else; a negative pair has no positive and no ignored location;
* the IoU loss and the centerness loss run over **every location inside the box** (l, t, r, b > 0),
  not only over the positives (and only when the batch has a positive).

Losses: cls 0.5 pos + 0.5 neg NLL (ignored locations left out); loc the IoU loss -log((I + 1) / (U + 1))
weighted by the centerness target; cen BCE-with-logits against sqrt(min(l,r)/max(l,r) * min(t,b)/max(t,b)).
Weights CLS 1, LOC 3, CEN 1. Not reproduced: the official ``nonzero().squeeze()`` makes the positive (or
negative) term 0 when exactly one location is positive (negative).
"""

from __future__ import annotations

import numpy as np
import torch

from .targets_car import car_losses

#: Positive when each of l, r (t, b) exceeds this fraction of the target's width (height): 0.5 * (w / 2).
POSITIVE = 0.25
#: Ignored (unless positive) when each of l, r (t, b) exceeds this fraction: 0.2 * (w / 2).
IGNORE = 0.1
#: Label of an ignored location.
IGNORED = -1


def gat_locations(output_size: int, stride: int = 8, offset: int = 45) -> np.ndarray:
    """S x S x 2 (x, y) location centres in search-crop px: stride * k + offset."""
    grid = np.arange(output_size, dtype=np.float32) * stride + offset
    xx, yy = np.meshgrid(grid, grid)
    return np.stack([xx, yy], axis=-1)


def gat_target(
    locations: np.ndarray, box: np.ndarray, negative: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One pair's labels S x S (1 / 0 / -1), ltrb targets 4 x S x S and in-box mask S x S (bool).

    Args:
        locations: S x S x 2 from :func:`gat_locations`.
        box: (x1, y1, x2, y2) of the target in the search crop, px.
        negative: a negative pair (every label 0, nothing inside a box).
    """
    x, y = locations[..., 0], locations[..., 1]
    ltrb = np.stack([x - box[0], y - box[1], box[2] - x, box[3] - y]).astype(np.float32)
    w, h = box[2] - box[0], box[3] - box[1]

    def inside(frac: float) -> np.ndarray:
        return (ltrb[0] > frac * w) & (ltrb[2] > frac * w) & (ltrb[1] > frac * h) & (ltrb[3] > frac * h)

    label = np.zeros(x.shape, np.int64)
    if negative:
        return label, ltrb, np.zeros(x.shape, bool)
    label[inside(IGNORE)] = IGNORED
    label[inside(POSITIVE)] = 1
    in_box = (ltrb > 0).all(axis=0)
    return label, ltrb, in_box


def gat_losses(
    cls: torch.Tensor,
    loc: torch.Tensor,
    cen: torch.Tensor,
    label: torch.Tensor,
    ltrb: torch.Tensor,
    in_box: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """SiamCAR's cls, loc (IoU) and centerness losses with SiamGAT's regression set: every location
    inside the box (``in_box``), not only the positives.

    Args:
        cls: B x 2 x S x S logits; loc: B x 4 x S x S ltrb px; cen: B x 1 x S x S logits;
        label: B x S x S (1 / 0 / -1); ltrb: B x 4 x S x S targets; in_box: B x S x S bool.
    """
    return car_losses(cls, loc, cen, label, ltrb, regress=in_box)
