"""pysot's training targets and losses for SiamRPN++ (trackers.md §6.3).

Anchors on the training grid are centred at search_size // 2; IoU > 0.6 positive (at most 16 sampled),
IoU < 0.3 negative (at most total - 16); negative pairs: only anchors within 7 x 7 cells of the
projected target are negatives (at most 16). Regression targets ((tx - ax) / aw, (ty - ay) / ah,
log(tw / aw), log(th / ah)) weighted 1 / num_pos on positives.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from .anchors import base_anchors


def training_anchors(output_size: int, search_size: int, stride: int, ratios, scales) -> np.ndarray:
    """4 x A x S x S (cx, cy, w, h) anchors in search-patch px (first centre 127 - (S // 2) * stride)."""
    shapes = base_anchors(stride, ratios, scales)
    ori = search_size // 2 - (output_size // 2) * stride
    grid = ori + np.arange(output_size) * stride
    a = len(shapes)
    out = np.zeros((4, a, output_size, output_size), np.float32)
    out[0] = grid[None, None, :]
    out[1] = grid[None, :, None]
    out[2] = shapes[:, 0, None, None]
    out[3] = shapes[:, 1, None, None]
    return out


def _iou(anchors: np.ndarray, box: np.ndarray) -> np.ndarray:
    cx, cy, w, h = anchors
    x1, y1, x2, y2 = cx - w * 0.5, cy - h * 0.5, cx + w * 0.5, cy + h * 0.5
    ix = np.clip(np.minimum(x2, box[2]) - np.maximum(x1, box[0]), 0, None)
    iy = np.clip(np.minimum(y2, box[3]) - np.maximum(y1, box[1]), 0, None)
    inter = ix * iy
    union = w * h + (box[2] - box[0]) * (box[3] - box[1]) - inter
    return inter / np.maximum(union, 1e-12)


def _select(index: tuple[np.ndarray, ...], keep: int, rng: np.random.Generator):
    n = len(index[0])
    if n <= keep:
        return index, n
    pick = rng.permutation(n)[:keep]
    return tuple(i[pick] for i in index), keep


def anchor_target(anchors: np.ndarray, box: np.ndarray, negative: bool, cfg, rng: np.random.Generator):
    """Labels A x S x S (1 pos, 0 neg, -1 ignore), deltas 4 x A x S x S, weights A x S x S for one pair."""
    _, a, s, _ = anchors.shape
    cls = -np.ones((a, s, s), np.int64)
    delta = np.zeros((4, a, s, s), np.float32)
    weight = np.zeros((a, s, s), np.float32)
    tcx, tcy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    tw, th = box[2] - box[0], box[3] - box[1]
    if negative:
        cx = s // 2 + int(np.ceil((tcx - cfg.search_size // 2) / cfg.stride + 0.5))
        cy = s // 2 + int(np.ceil((tcy - cfg.search_size // 2) / cfg.stride + 0.5))
        l, r = max(0, cx - 3), min(s, cx + 4)
        u, d = max(0, cy - 3), min(s, cy + 4)
        window = np.zeros((a, s, s), bool)
        window[:, u:d, l:r] = True
        neg, _ = _select(np.where(window), cfg.neg_num, rng)
        cls[neg] = 0
        return cls, delta, weight
    acx, acy, aw, ah = anchors
    delta[0] = (tcx - acx) / aw
    delta[1] = (tcy - acy) / ah
    delta[2] = np.log(max(tw, 1e-6) / aw)
    delta[3] = np.log(max(th, 1e-6) / ah)
    overlap = _iou(anchors, box)
    pos, pos_num = _select(np.where(overlap > cfg.thr_high), cfg.pos_num, rng)
    neg, _ = _select(np.where(overlap < cfg.thr_low), cfg.total_num - cfg.pos_num, rng)
    cls[pos] = 1
    weight[pos] = 1.0 / (pos_num + 1e-6)
    cls[neg] = 0
    return cls, delta, weight


def rpn_losses(
    cls: torch.Tensor, loc: torch.Tensor, label: torch.Tensor, delta: torch.Tensor, weight: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """cls loss (0.5 pos NLL + 0.5 neg NLL, log-softmax over 2 classes) and weighted L1 loc loss.

    Args:
        cls: B x 2A x S x S logits; loc: B x 4A x S x S; label: B x A x S x S (1 / 0 / -1);
        delta: B x 4 x A x S x S; weight: B x A x S x S.
    """
    b, a2, s, _ = cls.shape
    logp = F.log_softmax(cls.float().view(b, 2, a2 // 2, s, s), dim=1)

    pos, neg = label == 1, label == 0
    zero = logp.sum() * 0.0  # keeps the graph when a batch has no positive (or no negative) anchor
    loss_pos = -logp[:, 1][pos].mean() if bool(pos.any()) else zero
    loss_neg = -logp[:, 0][neg].mean() if bool(neg.any()) else zero
    loss_cls = 0.5 * loss_pos + 0.5 * loss_neg
    diff = (loc.float().view(b, 4, a2 // 2, s, s) - delta).abs().sum(dim=1)
    loss_loc = (diff * weight).sum() / b
    return loss_cls, loss_loc
