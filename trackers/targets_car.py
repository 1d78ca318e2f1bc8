"""SiamCAR's training targets and losses (trackers.md §6.3), on the S x S map of a 255 search crop.

Locations are (stride * j + offset, stride * i + offset) in search-patch px (offset 32 at 255: the same
31 + 1 as the tracker's). A location is positive when it lies in the central 40 % x 40 % of the target
(l, r > 0.3 w and t, b > 0.3 h); everything else is negative (no ignore label); negative pairs have no
positive. Losses: cls 0.5 pos + 0.5 neg NLL; loc the IoU loss -log((I + 1) / (U + 1)) on positives,
weighted by the centerness target; cen BCE-with-logits against sqrt(min(l,r)/max(l,r) * min(t,b)/max(t,b)).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

#: Positive when each of l, r (t, b) exceeds this fraction of the target's width (height).
CENTRAL = 0.3


def car_locations(output_size: int, search_size: int, stride: int) -> np.ndarray:
    """S x S x 2 (x, y) location centres in search-patch px."""
    offset = (search_size - (output_size - 1) * stride) // 2 + 1
    grid = np.arange(output_size, dtype=np.float32) * stride + offset
    xx, yy = np.meshgrid(grid, grid)
    return np.stack([xx, yy], axis=-1)


def car_target(locations: np.ndarray, box: np.ndarray, negative: bool) -> tuple[np.ndarray, np.ndarray]:
    """Labels S x S (1 / 0) and ltrb targets 4 x S x S for one pair (box = x1, y1, x2, y2)."""
    x, y = locations[..., 0], locations[..., 1]
    ltrb = np.stack([x - box[0], y - box[1], box[2] - x, box[3] - y]).astype(np.float32)
    w, h = box[2] - box[0], box[3] - box[1]
    pos = (
        (ltrb[0] > CENTRAL * w) & (ltrb[2] > CENTRAL * w) & (ltrb[1] > CENTRAL * h) & (ltrb[3] > CENTRAL * h)
    )
    label = np.zeros(x.shape, np.int64) if negative else pos.astype(np.int64)
    return label, ltrb


def centerness_target(ltrb: torch.Tensor) -> torch.Tensor:
    """sqrt(min(l,r)/max(l,r) * min(t,b)/max(t,b)) for N x 4 positive targets."""
    lr, tb = ltrb[:, [0, 2]], ltrb[:, [1, 3]]
    return torch.sqrt((lr.min(1).values / lr.max(1).values) * (tb.min(1).values / tb.max(1).values))


def iou_loss(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """-log((I + 1) / (U + 1)) of N x 4 ltrb boxes sharing a location; weighted mean if ``weight``."""
    p_area = (pred[:, 0] + pred[:, 2]) * (pred[:, 1] + pred[:, 3])
    t_area = (target[:, 0] + target[:, 2]) * (target[:, 1] + target[:, 3])
    wi = torch.min(pred[:, 0], target[:, 0]) + torch.min(pred[:, 2], target[:, 2])
    hi = torch.min(pred[:, 1], target[:, 1]) + torch.min(pred[:, 3], target[:, 3])
    inter = wi * hi
    losses = -torch.log((inter + 1.0) / (p_area + t_area - inter + 1.0))
    if weight is not None and float(weight.sum()) > 0:
        return (losses * weight).sum() / weight.sum()
    return losses.mean()


def car_losses(
    cls: torch.Tensor,
    loc: torch.Tensor,
    cen: torch.Tensor,
    label: torch.Tensor,
    ltrb: torch.Tensor,
    regress: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """cls, loc (IoU) and centerness losses.

    Args:
        cls: B x 2 x S x S logits; loc: B x 4 x S x S ltrb px; cen: B x 1 x S x S logits;
        label: B x S x S (1 / 0, -1 ignored); ltrb: B x 4 x S x S targets.
        regress: B x S x S bool, the locations the loc and centerness terms are taken on (default: the
            positives, SiamCAR; SiamGAT regresses every location inside the box). Both terms are 0
            without a positive.
    """
    logp = F.log_softmax(cls.float(), dim=1)
    pos, neg = label == 1, label == 0
    zero = logp.sum() * 0.0 + loc.float().sum() * 0.0 + cen.float().sum() * 0.0
    loss_pos = -logp[:, 1][pos].mean() if bool(pos.any()) else zero
    loss_neg = -logp[:, 0][neg].mean() if bool(neg.any()) else zero
    loss_cls = 0.5 * loss_pos + 0.5 * loss_neg
    if not bool(pos.any()):
        return loss_cls, zero, zero
    where = pos if regress is None else regress
    p = loc.float().permute(0, 2, 3, 1)[where]
    t = ltrb.float().permute(0, 2, 3, 1)[where]
    c = centerness_target(t)
    loss_loc = iou_loss(p, t, c)
    loss_cen = F.binary_cross_entropy_with_logits(cen.float()[:, 0][where], c)
    return loss_cls, loss_loc, loss_cen
