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

from nighttrack.errors import InputContractError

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
    """Which GT rows are valid under a mask kind of :class:`~nighttrack.rules.Rule`.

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


def _threshold_index(x: np.ndarray, thresholds: np.ndarray, scale: float) -> np.ndarray:
    """Number of ``thresholds`` strictly below each ``x`` (``searchsorted(..., side="left")``), for uniform
    thresholds ``k / scale``: a candidate ``ceil(x * scale)``, then an exact one-step correction against the
    thresholds themselves, so ties resolve bit for bit as a direct comparison would. ``x`` holds no NaN."""
    n = len(thresholds)
    c = x * scale
    np.ceil(c, out=c)
    np.clip(c, 0, n, out=c)
    k = c.astype(np.intp)
    ext = np.concatenate(([-np.inf], thresholds, [np.inf]))
    k += ext[1:][k] < x  # thresholds[k] < x: one more below
    k -= ext[k] >= x  # thresholds[k - 1] >= x: one fewer
    return k


def _integer_threshold_index(x: np.ndarray, n: int) -> np.ndarray:
    """The same for the integer thresholds 0..n-1: ``ceil(x)`` is exact, no correction needed."""
    c = np.ceil(x)
    np.clip(c, 0, n, out=c)
    return c.astype(np.intp)


def _rates(index: np.ndarray, seq_id: np.ndarray, n_seq: int, n_thr: int, above: bool) -> np.ndarray:
    """Per-sequence counts from per-frame threshold indices (0..n_thr).

    ``above``: a frame with index k is a hit at thresholds i < k (success); else at i >= k (precision).
    """
    hist = np.bincount(seq_id * (n_thr + 1) + index, minlength=n_seq * (n_thr + 1)).reshape(n_seq, n_thr + 1)
    if above:
        return np.cumsum(hist[:, ::-1], axis=1)[:, ::-1][:, 1:]
    return np.cumsum(hist, axis=1)[:, :n_thr]


def _valid_cols(x, y, w, h, cx, cy, kind: str) -> np.ndarray:
    """:func:`valid_mask` on column vectors (``cx``, ``cy``: the centres)."""
    if kind == "none":
        return np.ones(len(x), dtype=bool)
    if kind == "wh_positive":
        m = w > 0
        m &= h > 0
    elif kind == "all_positive":
        m = x > 0
        m &= y > 0
        m &= w > 0
        m &= h > 0
    elif kind == "centre_positive":
        m = cx > 0
        m &= cy > 0
    else:
        raise ValueError(f"unknown mask kind {kind!r}")
    return m


def _centre(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """x + (w - 1) / 2 (same rounding as the reference: addition commutes exactly)."""
    c = np.subtract(w, 1.0)
    c /= 2.0
    c += x
    return c


def _distance(dx: np.ndarray, dy: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """sqrt(dx**2 + dy**2), overwriting ``dx`` (and ``tmp``)."""
    dx *= dx
    dx += np.multiply(dy, dy, out=tmp)
    return np.sqrt(dx, out=dx)


def _repair_carry_previous(gt: np.ndarray, pred: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """OTB MATLAB repair on 4 x N column arrays: frame i >= 1 with w <= 0, h <= 0 or an all-NaN box, and
    a GT without NaN, takes the (already repaired) box of frame i - 1. MATLAB's ``if`` on a vector needs
    every element true, so a box with only some NaN fields is not repaired."""
    nan_p = np.isnan(pred)
    bad = (pred[2] <= 0) | (pred[3] <= 0) | (nan_p[0] & nan_p[1] & nan_p[2] & nan_p[3])
    nan_g = np.isnan(gt)
    replace = bad & ~(nan_g[0] | nan_g[1] | nan_g[2] | nan_g[3])
    return _carry_previous(pred, replace, starts)


def _carry_previous(pred: np.ndarray, replace: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Each frame flagged in ``replace`` (never a sequence start) takes the last unflagged box before it.

    ``replace`` (bool, N) is the callers' own temporary and is cleared at ``starts`` in place."""
    replace[starts] = False
    if not replace.any():
        return pred
    source = np.where(replace, 0, np.arange(pred.shape[1]))
    np.maximum.accumulate(source, out=source)
    return pred[:, source]


def _repair_carry_zero_size(pred: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """pytracking repair on 4 x N column arrays: frame i >= 1 whose prediction has w == 0 or h == 0 takes
    the (already repaired) box of frame i - 1."""
    replace = (pred[2] == 0) | (pred[3] == 0)
    return _carry_previous(pred, replace, starts)


def rule_violation(gt: np.ndarray, pred: np.ndarray, rule: str | Rule) -> str | None:
    """Why one sequence cannot be scored under ``rule`` (pytracking refuses NaN ground truth outside its
    'uav' tag, and NaN predictions or negative sizes), or ``None``. Frame 0 is not checked when the rule
    replaces it by the ground truth. Rows are 1-based in the message, like file lines."""
    rule = get_rule(rule)
    first = 1 if rule.frame0 == "groundtruth" else 0
    if rule.nan_gt == "error":
        rows = np.flatnonzero(np.isnan(gt).any(axis=1))
        if len(rows):
            return f"NaN ground truth at row {rows[0] + 1} ({len(rows)} rows); rule {rule.name} refuses it"
    if rule.bad_prediction == "error":
        p = pred[first:]
        with np.errstate(invalid="ignore"):
            bad = np.isnan(p).any(axis=1) | (p[:, 2] < 0) | (p[:, 3] < 0)
        rows = np.flatnonzero(bad)
        if len(rows):
            return (f"NaN or negative-size prediction at line {rows[0] + first + 1} ({len(rows)} lines); "
                    f"rule {rule.name} refuses it")  # fmt: skip
    return None


def _columns(arrays: SequenceABC[np.ndarray]) -> np.ndarray:
    """Concatenate N_s x 4 arrays into one C-contiguous 4 x N float64 array (fast column access)."""
    out = np.empty((4, sum(len(a) for a in arrays)), dtype=np.float64)
    np.concatenate(arrays, axis=0, out=out.T, casting="same_kind")
    return out


def score_sequences(
    groundtruths: SequenceABC[np.ndarray], predictions: SequenceABC[np.ndarray], rule: str | Rule = "pysot"
) -> Curves:
    """Score S sequences in one vectorised pass.

    Args:
        groundtruths: S arrays N_s x 4 (x, y, w, h), NaN rows allowed.
        predictions: S arrays of the same lengths (apply the length policy first,
            :func:`nighttrack.benchmarks.evaluation.match_length`), frame 0 included.
        rule: a rule-set name or :class:`~nighttrack.rules.Rule`.

    Returns:
        :class:`Curves`; a sequence with no frame left (``got10k-uav`` on an all-NaN GT) scores 0.
    """
    rule = get_rule(rule)
    n_seq = len(groundtruths)
    lengths = np.fromiter((len(g) for g in groundtruths), dtype=np.int64, count=n_seq)
    if n_seq == 0:
        return Curves(np.zeros((0, 21)), np.zeros((0, 51)), np.zeros((0, 51)), frames=lengths)
    for g, p in zip(groundtruths, predictions):
        if len(g) != len(p):
            raise ValueError(f"prediction has {len(p)} rows for {len(g)} ground-truth rows")
    gt, pred = _columns(groundtruths), _columns(predictions)
    if rule.nan_gt == "error" or rule.bad_prediction == "error":
        _check_refusals(gt, pred, lengths, rule, groundtruths, predictions)
    with np.errstate(invalid="ignore", divide="ignore"):
        return _score(gt, pred, lengths, rule)


def _check_refusals(gt, pred, lengths, rule: Rule, groundtruths, predictions) -> None:
    """One vectorised pass for the rule's refusals; the first offending sequence is named by its index."""
    bad = np.zeros(gt.shape[1], dtype=bool)
    if rule.nan_gt == "error":
        bad |= np.isnan(gt).any(axis=0)
    if rule.bad_prediction == "error":
        with np.errstate(invalid="ignore"):
            b = np.isnan(pred).any(axis=0) | (pred[2] < 0) | (pred[3] < 0)
        if rule.frame0 == "groundtruth":
            b[np.concatenate(([0], np.cumsum(lengths)[:-1]))] = False
        bad |= b
    if bad.any():
        i = int(np.searchsorted(np.cumsum(lengths), np.flatnonzero(bad)[0], side="right"))
        g, p = (np.asarray(a[i], dtype=np.float64) for a in (groundtruths, predictions))
        raise InputContractError(f"sequence {i}: {rule_violation(g, p, rule)}")


def _score(gt: np.ndarray, pred: np.ndarray, lengths: np.ndarray, rule: Rule) -> Curves:
    n_seq = len(lengths)
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    seq_id = np.repeat(np.arange(n_seq), lengths)
    if rule.frame0 == "groundtruth":
        pred[:, starts] = gt[:, starts]
    if rule.repair == "carry_previous":
        pred = _repair_carry_previous(gt, pred, starts)
    elif rule.repair == "carry_zero_size":
        pred = _repair_carry_zero_size(pred, starts)
    if rule.drop_nan_gt:
        nan_g = np.isnan(gt)
        keep = ~(nan_g[0] | nan_g[1] | nan_g[2] | nan_g[3])
        gt, pred, seq_id = gt[:, keep], pred[:, keep], seq_id[keep]
        frames = np.bincount(seq_id, minlength=n_seq)
    else:
        frames = lengths
    gx, gy, gw, gh = gt
    px, py, pw, ph = pred
    # In-place arithmetic throughout: each full-length temporary costs as much as the operation itself.
    # The order of every floating-point operation is the reference's (pysot's), so results are identical.
    tmp = np.empty_like(gx)

    # success: IoU > t; invalid GT or NaN IoU -> -1 (a miss at every threshold)
    inter = np.add(gx, gw)
    np.minimum(inter, np.add(px, pw, out=tmp), out=inter)
    inter -= np.maximum(gx, px, out=tmp)
    np.maximum(inter, 0.0, out=inter)
    ih = np.add(gy, gh)
    np.minimum(ih, np.add(py, ph, out=tmp), out=ih)
    ih -= np.maximum(gy, py, out=tmp)
    np.maximum(ih, 0.0, out=ih)
    inter *= ih
    union = np.multiply(gw, gh, out=ih)
    union += np.multiply(pw, ph, out=tmp)
    union -= inter
    if rule.union_eps:
        union += rule.union_eps
    iou = np.divide(inter, union, out=inter)
    if rule.clip_iou:
        np.clip(iou, 0.0, 1.0, out=iou)
    gcx, gcy = _centre(gx, gw), _centre(gy, gh)
    bad = ~_valid_cols(gx, gy, gw, gh, gcx, gcy, rule.success_mask)
    bad |= np.isnan(iou)
    np.copyto(iou, -1.0, where=bad)
    k_iou = _threshold_index(iou, SUCCESS_THRESHOLDS, 20.0)

    # precision: error <= d; invalid GT -> -1 (a hit everywhere); NaN -> +inf (a miss)
    pcx, pcy = _centre(px, pw), _centre(py, ph)
    p_mask = _valid_cols(gx, gy, gw, gh, gcx, gcy, rule.precision_mask)
    cle = _distance(np.subtract(gcx, pcx, out=iou), np.subtract(gcy, pcy, out=union), tmp)
    invalid = -1.0 if rule.invalid_precision == "hit" else np.inf
    np.copyto(cle, np.inf, where=np.isnan(cle))
    np.copyto(cle, invalid, where=~p_mask)
    k_cle = _integer_threshold_index(cle, len(PRECISION_THRESHOLDS))

    # normalised precision: centres over the GT size, then the distance
    if rule.norm_precision == "pysot":
        sw, sh = np.add(gw, PYSOT_NORM_EPS), np.add(gh, PYSOT_NORM_EPS)
    elif rule.norm_precision == "got10k":  # got10k master: over max(1, GT size), no mask
        sw, sh = np.maximum(gw, 1.0), np.maximum(gh, 1.0)
    else:  # pytracking: over the GT size
        sw, sh = gw, gh
    gcx /= sw
    gcy /= sh
    if rule.norm_precision == "pysot" and rule.precision_mask == "centre_positive":
        n_mask = gcx > 0
        n_mask &= gcy > 0
    else:
        n_mask = p_mask
    np.subtract(gcx, np.divide(pcx, sw, out=pcx), out=gcx)
    np.subtract(gcy, np.divide(pcy, sh, out=pcy), out=gcy)
    ncle = _distance(gcx, gcy, tmp)
    np.copyto(ncle, np.inf, where=np.isnan(ncle))
    np.copyto(ncle, invalid, where=~n_mask)
    k_ncle = _threshold_index(ncle, NORM_PRECISION_THRESHOLDS, 100.0)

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
