"""A deliberately plain OPE scorer: one Python loop over frames, rules read field by field.

It is the slow, obvious counterpart of :mod:`nighttrack.ope`: the oracle the tests compare against
(``nighttrack bench --part ope`` times the scorer against a pysot-toolkit-style numpy reference, one
pass per threshold, instead). Written from the rule table of shared/specs/benchmarks.md §3.3, without
numpy vectorisation or threshold-index tricks.
"""

from __future__ import annotations

import math

import numpy as np

from .ope import NORM_PRECISION_THRESHOLDS, PRECISION_THRESHOLDS, PYSOT_NORM_EPS, SUCCESS_THRESHOLDS
from .rules import Rule, get_rule


def _valid(box: list[float], kind: str) -> bool:
    x, y, w, h = box
    if kind == "none":
        return True
    if kind == "wh_positive":
        return w > 0 and h > 0
    if kind == "all_positive":
        return x > 0 and y > 0 and w > 0 and h > 0
    if kind == "centre_positive":
        return x + (w - 1) / 2 > 0 and y + (h - 1) / 2 > 0
    raise ValueError(kind)


def _iou(a: list[float], b: list[float], clip: bool, eps: float) -> float:
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    if any(math.isnan(v) for v in (*a, *b)):
        return math.nan
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter + eps
    if union == 0:
        return math.nan
    value = inter / union
    return min(1.0, max(0.0, value)) if clip else value


def _centre(b: list[float]) -> tuple[float, float]:
    return b[0] + (b[2] - 1) / 2, b[1] + (b[3] - 1) / 2


def reference_curves(gt: np.ndarray, pred: np.ndarray, rule: str | Rule = "pysot") -> dict[str, np.ndarray]:
    """One sequence's ``success`` (21), ``precision`` (51) and ``norm_precision`` (51) curves, frame by frame.

    Args:
        gt, pred: N x 4 (x, y, w, h) arrays of the same length.
    """
    rule = get_rule(rule)
    g = [list(map(float, r)) for r in gt]
    p = [list(map(float, r)) for r in pred]
    if rule.frame0 == "groundtruth":
        p[0] = list(g[0])
    if rule.repair == "carry_previous":
        for i in range(1, len(p)):
            all_nan = all(math.isnan(v) for v in p[i])
            bad = p[i][2] <= 0 or p[i][3] <= 0 or all_nan
            if bad and not any(math.isnan(v) for v in g[i]):
                p[i] = list(p[i - 1])
    elif rule.repair == "carry_zero_size":
        for i in range(1, len(p)):
            if p[i][2] == 0 or p[i][3] == 0:
                p[i] = list(p[i - 1])
    if rule.drop_nan_gt:
        pairs = [(a, b) for a, b in zip(g, p) if not any(math.isnan(v) for v in a)]
        g, p = [a for a, _ in pairs], [b for _, b in pairs]
    n = len(g)
    success = np.zeros(21)
    precision = np.zeros(51)
    norm = np.zeros(51)
    for a, b in zip(g, p):
        iou = _iou(a, b, rule.clip_iou, rule.union_eps) if _valid(a, rule.success_mask) else -1.0
        for i, t in enumerate(SUCCESS_THRESHOLDS):
            if not math.isnan(iou) and iou > t:
                success[i] += 1
        p_valid = _valid(a, rule.precision_mask)
        (ax, ay), (bx, by) = _centre(a), _centre(b)
        invalid = -1.0 if rule.invalid_precision == "hit" else math.inf
        err = math.sqrt((ax - bx) ** 2 + (ay - by) ** 2) if p_valid else invalid
        for i, t in enumerate(PRECISION_THRESHOLDS):
            if not math.isnan(err) and err <= t:
                precision[i] += 1
        if rule.norm_precision == "pysot":
            sw, sh = a[2] + PYSOT_NORM_EPS, a[3] + PYSOT_NORM_EPS
            nax, nay, nbx, nby = ax / sw, ay / sh, bx / sw, by / sh
            n_valid = (nax > 0 and nay > 0) if rule.precision_mask == "centre_positive" else p_valid
        elif rule.norm_precision == "got10k":
            sw, sh = max(1.0, a[2]), max(1.0, a[3])
            nax, nay, nbx, nby = ax / sw, ay / sh, bx / sw, by / sh
            n_valid = p_valid
        else:  # pytracking: over the GT size (only valid rows, w, h > 0, are divided)
            n_valid = p_valid
            sw, sh = (a[2], a[3]) if n_valid else (1.0, 1.0)
            nax, nay, nbx, nby = ax / sw, ay / sh, bx / sw, by / sh
        nerr = math.sqrt((nax - nbx) ** 2 + (nay - nby) ** 2) if n_valid else invalid
        for i, t in enumerate(NORM_PRECISION_THRESHOLDS):
            if not math.isnan(nerr) and nerr <= t:
                norm[i] += 1
    d = max(n, 1)
    return {"success": success / d, "precision": precision / d, "norm_precision": norm / d}
