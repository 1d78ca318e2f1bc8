"""SiamBAN's training targets and losses (hqucv/siamban ``datasets/point_target.py``, ``models/loss.py``).

Points are the S x S grid of the search crop, (x, y) = search_size // 2 + (k - S // 2) * stride px (31 to
223 at 255 / 25). With (cx, cy, w, h) the target's centre form, a point is

* **positive** inside the ellipse of semi-axes w / 4, h / 4 around the centre
  ((x - cx)^2 / (w/4)^2 + (y - cy)^2 / (h/4)^2 < 1), at most ``pos_num`` (16) sampled;
* **negative** outside the ellipse of semi-axes w / 2, h / 2 (> 1), at most ``total_num - pos_num``
  (48) sampled;
* ignored (-1) otherwise, and when not sampled.

A negative pair (the search crop holds another object) labels only the points inside the inner ellipse,
as negatives, at most ``neg_num`` (16). Regression targets are (l, t, r, b) = (x - x1, y - y1, x2 - x,
y2 - y) at every point. Losses: cls 0.5 * mean NLL over positives + 0.5 * mean NLL over negatives
(log-softmax over the 2 channels; an empty set adds 0); loc the linear IoU loss 1 - (I + 1) / (U + 1)
of the ltrb boxes, averaged over the positives. Total = cls_weight * cls + loc_weight * loc (1, 1).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from .targets import _select


def ban_points(output_size: int, search_size: int, stride: int) -> np.ndarray:
    """2 x S x S float32 (x, y) point positions in search-patch px (the training grid)."""
    ori = search_size // 2 - (output_size // 2) * stride
    grid = (ori + stride * np.arange(output_size)).astype(np.float32)
    xx, yy = np.meshgrid(grid, grid)
    return np.stack([xx, yy])


def _ellipse(points: np.ndarray, box: np.ndarray, fraction: float) -> np.ndarray:
    """(x - cx)^2 / (fraction w)^2 + (y - cy)^2 / (fraction h)^2 for every point (S x S)."""
    cx, cy = (box[0] + box[2]) * 0.5, (box[1] + box[3]) * 0.5
    w, h = box[2] - box[0], box[3] - box[1]
    return np.square(cx - points[0]) / np.square(w * fraction) + np.square(cy - points[1]) / np.square(
        h * fraction
    )


def point_target(
    points: np.ndarray, box: np.ndarray, negative: bool, cfg, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Labels S x S (1 pos, 0 neg, -1 ignore) and ltrb targets 4 x S x S float32 for one pair.

    Args:
        points: 2 x S x S (x, y) from :func:`ban_points`.
        box: the target in the search crop, (x1, y1, x2, y2) px.
        negative: a negative pair (see the module docstring).
        cfg: has ``pos_num``, ``total_num``, ``neg_num`` (a ``TrainConfig``).
        rng: the sampler's generator (which points are kept when there are too many).
    """
    s = points.shape[1]
    cls = -np.ones((s, s), np.int64)
    delta = np.zeros((4, s, s), np.float32)
    if negative:
        neg, _ = _select(np.where(_ellipse(points, box, 0.25) < 1), cfg.neg_num, rng)
        cls[neg] = 0
        return cls, delta
    delta[0] = points[0] - box[0]
    delta[1] = points[1] - box[1]
    delta[2] = box[2] - points[0]
    delta[3] = box[3] - points[1]
    pos, _ = _select(np.where(_ellipse(points, box, 0.25) < 1), cfg.pos_num, rng)
    neg, _ = _select(np.where(_ellipse(points, box, 0.5) > 1), cfg.total_num - cfg.pos_num, rng)
    cls[pos] = 1
    cls[neg] = 0
    return cls, delta


def linear_iou_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean of 1 - (I + 1) / (U + 1) over N x 4 (l, t, r, b) boxes sharing their points."""
    p_area = (pred[:, 0] + pred[:, 2]) * (pred[:, 1] + pred[:, 3])
    t_area = (target[:, 0] + target[:, 2]) * (target[:, 1] + target[:, 3])
    wi = torch.min(pred[:, 0], target[:, 0]) + torch.min(pred[:, 2], target[:, 2])
    hi = torch.min(pred[:, 1], target[:, 1]) + torch.min(pred[:, 3], target[:, 3])
    inter = wi * hi
    union = p_area + t_area - inter
    return (1.0 - (inter + 1.0) / (union + 1.0)).mean()


def ban_losses(
    cls: torch.Tensor, loc: torch.Tensor, label: torch.Tensor, delta: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """cls (0.5 pos NLL + 0.5 neg NLL) and linear IoU loc losses.

    Args:
        cls: B x 2 x S x S logits; loc: B x 4 x S x S (l, t, r, b) px; label: B x S x S (1 / 0 / -1);
        delta: B x 4 x S x S ltrb targets.
    """
    logp = F.log_softmax(cls.float(), dim=1)
    pos, neg = label == 1, label == 0
    zero = logp.sum() * 0.0 + loc.float().sum() * 0.0  # keeps the graph when a set is empty
    loss_pos = -logp[:, 1][pos].mean() if bool(pos.any()) else zero
    loss_neg = -logp[:, 0][neg].mean() if bool(neg.any()) else zero
    loss_cls = 0.5 * loss_pos + 0.5 * loss_neg
    if not bool(pos.any()):  # the official loss asserts here (a batch of negative pairs only)
        return loss_cls, zero
    p = loc.float().permute(0, 2, 3, 1)[pos]
    t = delta.float().permute(0, 2, 3, 1)[pos]
    return loss_cls, linear_iou_loss(p, t)
