"""Vectorised one-pass-evaluation metrics (spec §3): pure numpy functions, no file access.

Boxes are N x 4 float arrays of (x, y, w, h) in pixels, 0-based. Per frame: IoU (intersection over
union of the two rectangles, no +1 pixel, clipped to [0, 1]) and the centre location error between the
centres (x + (w - 1)/2, y + (h - 1)/2). Per sequence: the success curve S(t) = fraction of frames with
IoU **>** t at the 21 thresholds t = i * 0.05; the precision curve P(d) = fraction with error **<=** d
at d = 0..50 px; the normalised precision curve at k/100, k = 0..50. All sequences of a tracker are
scored in one pass over the concatenated frames (per-frame threshold index + one ``bincount``).
"""

from __future__ import annotations

from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass

import numpy as np

from .rules import Rule, get_rule

#: Success thresholds i * 0.05, i = 0..20 (bit-identical to pysot's ``np.arange(0, 1.05, 0.05)``).
SUCCESS_THRESHOLDS = np.arange(21) * 0.05
#: Precision thresholds 0..50 px.
PRECISION_THRESHOLDS = np.arange(51, dtype=np.float64)
#: Normalised precision thresholds k/100, k = 0..50.
NORM_PRECISION_THRESHOLDS = np.arange(51) / 100
#: Index of P@20 (20 px) and of normalised P@0.20 in their curves.
PRECISION_INDEX = 20
#: pysot's guard against a zero GT size in the normalised centre.
PYSOT_NORM_EPS = 1e-16


def iou_xywh(a: np.ndarray, b: np.ndarray, clip: bool = True, union_eps: float = 0.0) -> np.ndarray:
    """Row-wise IoU of two N x 4 (x, y, w, h) arrays; NaN where a box has NaN or the union is 0.

    Args:
        a, b: N x 4 boxes in pixels.
        clip: clip to [0, 1] (pysot, got10k); the OTB MATLAB toolkit does not.
        union_eps: added to the union (got10k adds machine epsilon).
    """
    ax, ay, aw, ah = a.T
    bx, by, bw, bh = b.T
    iw = np.maximum(np.minimum(ax + aw, bx + bw) - np.maximum(ax, bx), 0.0)
    ih = np.maximum(np.minimum(ay + ah, by + bh) - np.maximum(ay, by), 0.0)
    inter = iw * ih
    union = aw * ah + bw * bh - inter + union_eps
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = inter / union
    if clip:
        iou = np.clip(iou, 0.0, 1.0)
    return iou


def centres(boxes: np.ndarray) -> np.ndarray:
    """N x 2 centres (x + (w - 1)/2, y + (h - 1)/2), the convention of every OPE toolkit."""
    return boxes[:, :2] + (boxes[:, 2:] - 1.0) / 2.0


def centre_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean distance in pixels between the centres of two N x 4 box arrays."""
    d = centres(a) - centres(b)
    return np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)


def valid_mask(gt: np.ndarray, kind: str) -> np.ndarray:
    """Which GT rows are valid under a mask kind of :class:`~nighttrack.benchmarks.rules.Rule`.

    ``none``: all; ``wh_positive``: w > 0 and h > 0; ``all_positive``: x, y, w, h all > 0;
    ``centre_positive``: centre x > 0 and centre y > 0. NaN compares false, so NaN rows are invalid.
    """
    if kind == "none":
        return np.ones(len(gt), dtype=bool)
    with np.errstate(invalid="ignore"):
        if kind == "wh_positive":
            return (gt[:, 2] > 0) & (gt[:, 3] > 0)
        if kind == "all_positive":
            return (gt > 0).all(axis=1)
        if kind == "centre_positive":
            return (centres(gt) > 0).all(axis=1)
    raise ValueError(f"unknown mask kind {kind!r}")


@dataclass
class Curves:
    """Per-sequence OPE curves of one tracker.

    Attributes:
        success: S x 21 success rates at :data:`SUCCESS_THRESHOLDS`.
        precision: S x 51 precision at :data:`PRECISION_THRESHOLDS` (px).
        norm_precision: S x 51 normalised precision at :data:`NORM_PRECISION_THRESHOLDS`.
        frames: S frame counts used as denominators.
    """

    success: np.ndarray
    precision: np.ndarray
    norm_precision: np.ndarray
    frames: np.ndarray


def _rates(index: np.ndarray, seq_id: np.ndarray, n_seq: int, n_thr: int, above: bool) -> np.ndarray:
    """Per-sequence counts from per-frame threshold indices (0..n_thr).

    ``above``: a frame with index k is a hit at thresholds i < k (success); else at i >= k (precision).
    """
    hist = np.bincount(seq_id * (n_thr + 1) + index, minlength=n_seq * (n_thr + 1)).reshape(n_seq, n_thr + 1)
    if above:
        return np.cumsum(hist[:, ::-1], axis=1)[:, ::-1][:, 1:]
    return np.cumsum(hist, axis=1)[:, :n_thr]


def _repair_carry_previous(gt: np.ndarray, pred: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """OTB MATLAB repair: frame i >= 1 with w <= 0, h <= 0 or an all-NaN box, and a GT without NaN,
    takes the (already repaired) box of frame i - 1. MATLAB's ``if`` on a vector needs every element
    true, so a box with only some NaN fields is not repaired."""
    with np.errstate(invalid="ignore"):
        bad = (pred[:, 2] <= 0) | (pred[:, 3] <= 0) | np.isnan(pred).all(axis=1)
    replace = bad & ~np.isnan(gt).any(axis=1)
    replace[starts] = False
    if not replace.any():
        return pred
    source = np.where(replace, 0, np.arange(len(pred)))
    np.maximum.accumulate(source, out=source)
    return pred[source]


def score_sequences(
    groundtruths: SequenceABC[np.ndarray], predictions: SequenceABC[np.ndarray], rule: str | Rule = "pysot"
) -> Curves:
    """Score S sequences in one vectorised pass.

    Args:
        groundtruths: S arrays N_s x 4 (x, y, w, h), NaN rows allowed.
        predictions: S arrays of the same lengths (apply the length policy first,
            :func:`nighttrack.benchmarks.evaluation.match_length`), frame 0 included.
        rule: a rule-set name or :class:`~nighttrack.benchmarks.rules.Rule`.

    Returns:
        :class:`Curves`; a sequence with no frame left (``got10k-uav`` on an all-NaN GT) scores 0.
    """
    rule = get_rule(rule)
    n_seq = len(groundtruths)
    lengths = np.fromiter((len(g) for g in groundtruths), dtype=np.int64, count=n_seq)
    if n_seq == 0:
        empty = np.zeros((0, 21)), np.zeros((0, 51)), np.zeros((0, 51))
        return Curves(*empty, frames=lengths)
    for g, p in zip(groundtruths, predictions):
        if len(g) != len(p):
            raise ValueError(f"prediction has {len(p)} rows for {len(g)} ground-truth rows")
    gt = np.concatenate(groundtruths).astype(np.float64, copy=False)
    pred = np.concatenate(predictions).astype(np.float64, copy=False)
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    seq_id = np.repeat(np.arange(n_seq), lengths)
    if rule.frame0 == "groundtruth":
        pred[starts] = gt[starts]  # pred is a fresh array (np.concatenate copies)
    if rule.repair == "carry_previous":
        pred = _repair_carry_previous(gt, pred, starts)
    if rule.drop_nan_gt:
        keep = ~np.isnan(gt).any(axis=1)
        gt, pred, seq_id = gt[keep], pred[keep], seq_id[keep]
        frames = np.bincount(seq_id, minlength=n_seq)
    else:
        frames = lengths

    iou = iou_xywh(gt, pred, clip=rule.clip_iou, union_eps=rule.union_eps)
    iou[~valid_mask(gt, rule.success_mask) | np.isnan(iou)] = -1.0  # invalid or NaN: a miss
    k_iou = np.searchsorted(SUCCESS_THRESHOLDS, iou, side="left")  # thresholds strictly below IoU

    p_mask = valid_mask(gt, rule.precision_mask)
    cle = centre_error(gt, pred)
    cle[np.isnan(cle)] = np.inf  # NaN prediction: a miss
    cle[~p_mask] = -1.0  # invalid GT: a hit at every threshold
    k_cle = np.searchsorted(PRECISION_THRESHOLDS, cle, side="left")  # first threshold >= error

    if rule.norm_precision == "pysot":
        size = gt[:, 2:] + PYSOT_NORM_EPS
        gc, pc = centres(gt) / size, centres(pred) / size
        with np.errstate(invalid="ignore"):
            n_mask = (gc > 0).all(axis=1) if rule.precision_mask == "centre_positive" else p_mask
    else:  # got10k master: centre difference over max(1, GT size), no mask
        size = np.maximum(gt[:, 2:], 1.0)
        gc, pc = centres(gt) / size, centres(pred) / size
        n_mask = p_mask
    d = gc - pc
    ncle = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    ncle[np.isnan(ncle)] = np.inf
    ncle[~n_mask] = -1.0
    k_ncle = np.searchsorted(NORM_PRECISION_THRESHOLDS, ncle, side="left")

    denom = np.maximum(frames, 1)[:, None].astype(np.float64)
    return Curves(
        success=_rates(k_iou, seq_id, n_seq, len(SUCCESS_THRESHOLDS), above=True) / denom,
        precision=_rates(k_cle, seq_id, n_seq, len(PRECISION_THRESHOLDS), above=False) / denom,
        norm_precision=_rates(k_ncle, seq_id, n_seq, len(NORM_PRECISION_THRESHOLDS), above=False) / denom,
        frames=np.asarray(frames),
    )


def score_sequence(gt: np.ndarray, pred: np.ndarray, rule: str | Rule = "pysot") -> Curves:
    """Score one sequence (a 1-row :class:`Curves`)."""
    return score_sequences([gt], [pred], rule)
