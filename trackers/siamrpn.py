"""pysot's SiamRPNTracker maths (trackers.md §3.1-3.3) on our network and crop.

Per frame: crop the search region (s_x = s_z * instance / exemplar), run the network with the template
kernels computed once at init, decode anchors, apply the scale/ratio penalty and the Hann window, pick
the best anchor, update the centre fully and the size with lr = penalty * score * LR, clip.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from nighttrack.types import TrackResult

from .anchors import grid_anchors, hann_window
from .base import SiameseTracker
from .presets import RPNParams

#: Minimum box side (px) after clipping, as in pysot.
MIN_SIDE = 10
#: What a step returns when the response is not finite (replaced by the last box, score 0).
DEGENERATE = TrackResult((float("nan"),) * 4, 0.0)


def change(r: np.ndarray) -> np.ndarray:
    """max(r, 1 / r): a ratio's distance from 1, symmetric in r and 1 / r."""
    return np.maximum(r, 1.0 / r)


def padded_size(w: np.ndarray | float, h: np.ndarray | float) -> np.ndarray:
    """sqrt((w + p)(h + p)) with p = (w + h) / 2."""
    pad = (w + h) * 0.5
    return np.sqrt((w + pad) * (h + pad))


def size_penalty(
    size: np.ndarray, w: np.ndarray | float, h: np.ndarray | float, scale_z: float, penalty_k: float
) -> np.ndarray:
    """pysot's scale and ratio change penalty exp(-(r_c s_c - 1) k), in (0, 1].

    Args:
        size: the previous target (w, h) in frame px (scaled by ``scale_z`` to crop px here).
        w, h: the candidates' sizes (crop px in every official tracker; SiamCAR's update step passes
            frame px, as its official code does).
        scale_z: crop px per frame px.
        penalty_k: the preset's ``penalty_k``.
    """
    s_c = change(padded_size(w, h) / padded_size(size[0] * scale_z, size[1] * scale_z))
    r_c = change((size[0] / size[1]) / (w / h))
    return np.exp(-(r_c * s_c - 1) * penalty_k)


def decode_scores(cls: torch.Tensor) -> np.ndarray:
    """1 x 2A x S x S logits -> foreground probabilities, length A*S*S in (anchor, row, col) order."""
    a2 = cls.shape[1]
    logits = cls.float()[0].reshape(2, (a2 // 2) * cls.shape[2] * cls.shape[3])
    return F.softmax(logits, dim=0)[1].cpu().numpy()


def decode_boxes(loc: torch.Tensor, anchors: np.ndarray) -> np.ndarray:
    """1 x 4A x S x S deltas -> 4 x (A*S*S) (cx, cy, w, h) in search-patch px around the patch centre."""
    delta = loc.float()[0].reshape(4, -1).cpu().numpy()
    out = np.empty_like(delta)
    out[0] = delta[0] * anchors[:, 2] + anchors[:, 0]
    out[1] = delta[1] * anchors[:, 3] + anchors[:, 1]
    out[2] = np.exp(delta[2]) * anchors[:, 2]
    out[3] = np.exp(delta[3]) * anchors[:, 3]
    return out


def penalised_update(
    tracker: SiameseTracker, frame: np.ndarray, score: np.ndarray, pred: np.ndarray, scale_z: float
) -> TrackResult:
    """pysot's selection and update, shared by the anchor (SiamRPN++) and point (SiamBAN) trackers.

    Scale and ratio change penalty (``penalty_k``), cosine window (``window_influence``), argmax, the
    size smoothed by ``lr`` x penalty x score, the centre and size clipped to the frame; sets
    ``tracker.center`` / ``tracker.size``.

    Args:
        tracker: the tracker (its ``params``, ``size``, ``center``, ``window``).
        frame: the H x W x 3 frame (for the clipping).
        score: N foreground probabilities (anchors or points, the window's order).
        pred: 4 x N boxes (cx, cy, w, h) in search-crop px around the crop centre.
        scale_z: crop px per frame px.
    """
    p = tracker.params
    penalty = size_penalty(tracker.size, pred[2], pred[3], scale_z, p.penalty_k)
    pscore = penalty * score
    pscore = pscore * (1 - p.window_influence) + tracker.window * p.window_influence
    best = int(np.argmax(pscore))
    if not np.isfinite(pscore[best]):
        return DEGENERATE

    bbox = pred[:, best] / scale_z
    lr = penalty[best] * score[best] * p.lr
    cx = bbox[0] + tracker.center[0]
    cy = bbox[1] + tracker.center[1]
    width = tracker.size[0] * (1 - lr) + bbox[2] * lr
    height = tracker.size[1] * (1 - lr) + bbox[3] * lr
    if not np.isfinite([cx, cy, width, height]).all():
        return DEGENERATE  # the base class keeps the last box with score 0
    img_h, img_w = frame.shape[:2]
    cx = max(0.0, min(float(cx), img_w))
    cy = max(0.0, min(float(cy), img_h))
    width = max(float(MIN_SIDE), min(float(width), img_w))
    height = max(float(MIN_SIDE), min(float(height), img_h))
    tracker.center = np.array([cx, cy])
    tracker.size = np.array([width, height])
    return TrackResult(tracker.last_box(), float(score[best]))


class SiamRPNTracker(SiameseTracker):
    """SiamRPN++ (alex / mobilev2 / r50 networks) with pysot's post-processing.

    Args:
        net: a :class:`~nighttrack.trackers.models.SiamRPNModel`.
        params: the test-time hyperparameters.
        official: also reproduce ``half_pixel`` (the returned x, y are cx - w / 2 while the centre
            came in as x + (w - 1) / 2, trackers.md §3.3) and ``avg_truncate``; the default returns
            cx - (w - 1) / 2 so a still target keeps its box.
        preprocess, device, precision, names (``variant``, ``preset``, ``channels_last``): see
            :class:`~nighttrack.trackers.base.SiameseTracker`.
    """

    name = "siamrpnpp"

    def __init__(
        self,
        net,
        params: RPNParams,
        preprocess=None,
        device="cpu",
        precision="auto",
        official=False,
        **names: Any,
    ):
        super().__init__(net, preprocess, device, precision, official, **names)
        self.params = params
        self.score_size = params.score_size
        self.anchors = grid_anchors(self.score_size, params.stride, params.ratios, params.scales)
        self.anchor_num = len(params.ratios) * len(params.scales)
        self.window = hann_window(self.score_size, self.anchor_num)

    def _track(self, frame: np.ndarray) -> TrackResult:
        out, scale_z = self._search(frame)
        self._check_map(out["cls"])
        score = decode_scores(out["cls"])
        self.last_response = score.reshape(self.anchor_num, self.score_size, self.score_size).max(axis=0)
        pred = decode_boxes(out["loc"], self.anchors)

        return penalised_update(self, frame, score, pred, scale_z)
