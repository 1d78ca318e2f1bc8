"""SiamCAR's tracker maths (trackers.md §3.5): upsampled scores, two-pass peak search, hp rows.

Quirks reproduced with ``official=True``: ``car_coarse_clip`` (the coarse cell index is clipped to
[0, score_size] instead of score_size - 1), ``car_score_size`` (score_size is taken from the preset,
not derived from the search size), ``half_pixel`` and ``avg_truncate``. Never reproduced: the
NumPy 2 ``ndarray.ptp`` crash (``np.ptp`` is used).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import torch.nn.functional as F

from nighttrack.types import TrackResult

from .base import SiameseTracker
from .presets import CARParams
from .siamrpn import DEGENERATE, size_penalty

#: SiamCAR's score size is derived as (instance - exemplar) // stride + 1 + this (8 for ResNet-50).
CAR_BASE_SIZE = 8


def _clip(v: float, lo: float, hi: float) -> float:
    return max(lo, min(v, hi))


def decode_car(out: dict, official: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A CAR head's output (batch 1) as maps: foreground probability S x S, min-max normalised
    centerness S x S, and ltrb 4 x S x S (crop px: l, t, r, b).

    A flat centerness map carries no preference: it becomes ones (the official code divides by 0,
    which ``official`` keeps).
    """
    cls = F.softmax(out["cls"].float(), dim=1)[0, 1].cpu().numpy()
    cen = out["cen"].float()[0, 0].cpu().numpy()
    spread = np.ptp(cen)
    if spread > 0 or official:
        cen = (cen - cen.min()) / spread
    else:
        cen = np.ones_like(cen)
    return cls, cen, out["loc"].float()[0].cpu().numpy()


def refine_peak(
    tracker: SiameseTracker,
    frame: np.ndarray,
    p_up: np.ndarray,
    cls_up: np.ndarray,
    lrtbs_up: np.ndarray,
    coarse: tuple[int, int],
    region: np.ndarray,
    bounds: tuple[int, int],
    offset: float,
    scale_z: float,
) -> tuple[int, int] | None:
    """SiamCAR's fine step (shared with SiamGAT): the peak near the coarse one, and the box update.

    Around the coarse peak ``coarse`` (row, col on the upsampled map) a box mask bounded by the coarse
    cell's ltrb ``region`` (each side clipped to ``bounds``, halved) selects the fine peak of the
    penalised score ``p_up``. Its displacement (upsampled cell k at crop px ``offset + k``) moves the
    centre; the size is smoothed by ``lr`` x the second penalty x the class score, the centre and size
    clipped to the frame (sides of at least 1 px outside official mode). Sets ``tracker.center`` and
    ``tracker.size``.

    Returns:
        The fine peak (row, col) on the upsampled map, or ``None`` when the update is not finite.
    """
    p = tracker.params
    r_hp, c_hp = coarse
    lo, hi = bounds
    upsize = p_up.shape[0]
    left = int(min(c_hp, _clip(region[0], lo, hi)) / 2)
    top = int(min(r_hp, _clip(region[1], lo, hi)) / 2)
    right = int(min(upsize - c_hp, _clip(region[2], lo, hi)) / 2)
    bottom = int(min(upsize - r_hp, _clip(region[3], lo, hi)) / 2)
    mask = np.zeros_like(p_up)
    mask[r_hp - top : r_hp + bottom + 1, c_hp - left : c_hp + right + 1] = 1
    r_up, c_up = np.unravel_index(int((p_up * mask).argmax()), p_up.shape)

    disp_r = (r_up + offset - (p.instance_size - 1) / 2) / scale_z
    disp_c = (c_up + offset - (p.instance_size - 1) / 2) / scale_z
    new_cx = disp_c + tracker.center[0]
    new_cy = disp_r + tracker.center[1]
    ltrb = lrtbs_up[r_up, c_up]
    ave_w = (ltrb[0] + ltrb[2]) / scale_z
    ave_h = (ltrb[1] + ltrb[3]) / scale_z
    # as the official code: the frame-px size against the crop-px previous size
    penalty2 = float(size_penalty(tracker.size, ave_w, ave_h, scale_z, p.penalty_k))
    lr = penalty2 * float(cls_up[r_up, c_up]) * p.lr
    width = lr * ave_w + (1 - lr) * tracker.size[0]
    height = lr * ave_h + (1 - lr) * tracker.size[1]
    if not np.isfinite([new_cx, new_cy, width, height]).all():
        return None
    img_h, img_w = frame.shape[:2]
    tracker.center = np.array([_clip(float(new_cx), 0, img_w), _clip(float(new_cy), 0, img_h)])
    tracker.size = np.array([_clip(float(width), 0, img_w), _clip(float(height), 0, img_h)])
    if not tracker.official:  # a zero-size box would make the next crop (and scale_z) degenerate
        tracker.size = np.maximum(tracker.size, 1.0)
    return int(r_up), int(c_up)


class SiamCARTracker(SiameseTracker):
    """SiamCAR (ResNet-50 + CAR head) with the official post-processing.

    Args:
        net: a :class:`~nighttrack.trackers.models.SiamCARModel`.
        params: test-time hyperparameters incl. the per-dataset ``lr``, ``penalty_k``, ``window_lr``.
        official: reproduce the quirks listed in the module docstring.
        names: ``variant``, ``preset``, ``channels_last`` (see
            :class:`~nighttrack.trackers.base.SiameseTracker`).
    """

    name = "siamcar"

    def __init__(
        self,
        net,
        params: CARParams,
        preprocess=None,
        device="cpu",
        precision="auto",
        official=False,
        **names: Any,
    ):
        super().__init__(net, preprocess, device, precision, official, **names)
        derived = (params.instance_size - params.exemplar_size) // params.stride + 1 + CAR_BASE_SIZE
        self.score_size = params.score_size if official else derived
        self.params = params
        h = np.hanning(self.score_size)
        self.window = np.outer(h, h)
        self.upsize = (self.score_size - 1) * params.stride + 1

    def _track(self, frame: np.ndarray) -> TrackResult:
        p = self.params
        out, scale_z = self._search(frame)
        s = self.score_size
        self._check_map(out["cls"], f"score_size is {s}; set score_size = (instance - 127) // 8 + 9")
        cls, cen, lrtbs = decode_car(out, self.official)
        self.last_response = cls * cen  # the foreground score, before the penalty and the window

        penalty = size_penalty(self.size, lrtbs[0] + lrtbs[2], lrtbs[1] + lrtbs[3], scale_z, p.penalty_k)
        p_score = penalty * cls * cen
        if not np.isfinite(p_score).all():
            return DEGENERATE  # e.g. a flat centerness map in official mode (0 / 0)
        hp_score = p_score * (1 - p.window_lr) + self.window * p.window_lr if p.hanming else p_score
        up = (self.upsize, self.upsize)
        hp_up = cv2.resize(hp_score, up, interpolation=cv2.INTER_CUBIC)
        p_up = cv2.resize(p_score, up, interpolation=cv2.INTER_CUBIC)
        cls_up = cv2.resize(cls, up, interpolation=cv2.INTER_CUBIC)
        lrtbs_hw = np.ascontiguousarray(lrtbs.transpose(1, 2, 0))
        lrtbs_up = cv2.resize(lrtbs_hw, up, interpolation=cv2.INTER_CUBIC)

        # coarse location on the windowed score, then the fine peak inside a box mask (no window)
        r_hp, c_hp = np.unravel_index(int(hp_up.argmax()), hp_up.shape)
        ratio = self.upsize / s
        top = s if self.official else s - 1
        r = int(_clip(int(round(r_hp / ratio)), 0, top))
        c = int(_clip(int(round(c_hp / ratio)), 0, top))
        lo, hi = int(p.region_s * p.exemplar_size), int(p.region_l * p.exemplar_size)
        region = lrtbs_hw[min(r, s - 1), min(c, s - 1)]
        offset = int((p.instance_size - (s - 1) * p.stride) / 2)
        peak = refine_peak(
            self, frame, p_up, cls_up, lrtbs_up, (r_hp, c_hp), region, (lo, hi), offset, scale_z
        )
        if peak is None:
            return DEGENERATE
        return TrackResult(self.last_box(), float(np.clip(cls_up[peak], 0.0, 1.0)))
