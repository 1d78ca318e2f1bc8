"""SiamMask (pysot ``siammask_r50_l3`` and ``SiamMaskTracker``; trackers.md §2.7, §3.1-3.3).

Network (:class:`SiamMaskModel`, official keys ``backbone.`` / ``neck.`` / ``rpn_head.`` /
``mask_head.`` / ``refine_head.``): the atrous ResNet-50 up to layer3 (``used_layers`` [0, 1, 2, 3],
layer4 not built), a one-level neck 1024 -> 256 on layer3, one DepthwiseRPN, the ``MaskCorr`` and the
``Refine`` module (:mod:`.heads.mask`).

Tracking, per frame (:class:`SiamMaskTracker`):

1. the SiamRPN++ step on the RPN outputs: anchors, penalty, window, lr, clipping (the state follows
   the RPN box only; the mask never feeds back);
2. the refine module at the best anchor's location gives a 127 x 127 mask of the template-sized
   window centred there; its sigmoid is warped back into the frame (bilinear, 0 outside);
3. pixels above ``mask_threshold`` form the binary mask; the largest external contour, if its area
   exceeds ``min_mask_area``, gives the rotated rectangle (``cv2.minAreaRect`` -> 4 corners,
   :attr:`SiamMaskTracker.polygon`); otherwise the polygon is the RPN box's corners;
4. the reported box (``box_mode``): ``rpn`` (default) is the RPN box, which is what the official OPE
   scripts report (pysot ``tools/test.py`` on OPE benchmarks, SNOT ``test_siammask.py``, CGDenoiser's
   SiamMask pipeline); ``rotated`` (preset ``rotated``) is that rectangle as an axis-aligned (x, y, w, h)
   with the same centre and area (pysot's ``get_axis_aligned_bbox``, the conversion its toolkit applies
   to rotated boxes).

``official=True`` reproduces the official numerics (see :func:`mask_to_frame` for the mask geometry,
and docs/trackers.md for the list); the crashes of the official code on today's libraries (the
``cv2.__version__`` test that picks the wrong ``findContours`` signature on OpenCV >= 4.10 and 5,
``np.float``) are never reproduced.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import torch
from torch import nn

from nighttrack.config import in_range
from nighttrack.crop import context_size, crop_window
from nighttrack.errors import ConfigError
from nighttrack.types import Box, TrackResult

from .backbones import build_backbone
from .heads.mask import COARSE_SIZE, MASK_SIZE, MaskCorr, Refine
from .heads.rpn import DepthwiseRPN
from .models import ModelConfig
from .neck import AdjustAllLayer
from .presets import RPNParams
from .siamrpn import DEGENERATE, MIN_SIDE, SiamRPNTracker, decode_boxes, decode_scores, size_penalty

#: The reported-box choices of :class:`MaskParams`.
BOX_MODES = ("rotated", "rpn")


@dataclass(frozen=True)
class MaskParams(RPNParams):
    """SiamMask test-time hyperparameters: :class:`~.presets.RPNParams` plus the mask's.

    Defaults are pysot's ``config.py`` ones; the ``siammask_r50_l3`` values (penalty 0.10, window 0.41,
    lr 0.32, mask threshold 0.15) are the variant's ``track`` block in ``presets/siammask.yaml``.

    Attributes:
        mask_threshold: mask probability (in [0, 1]) above which a frame pixel is target (pysot
            ``TRACK.MASK_THERSHOLD``, spelt so in the code).
        min_mask_area: area in frame px^2 the largest contour must exceed for the mask to give the
            polygon (hard-coded 100 in the official tracker); below it the RPN box's corners are used.
        box_mode: the box ``track`` returns: ``rpn`` (default: the RPN box, what the official OPE scripts
            report, so that a default OPE run follows the published protocol) or ``rotated`` (the mask's
            rotated rectangle as an area-preserving axis-aligned box; the polygon is kept either way).
    """

    mask_threshold: float = field(default=0.30, metadata=in_range(0, 1))
    min_mask_area: float = field(default=100.0, metadata=in_range(0, None))
    box_mode: str = "rpn"


class SiamMaskModel(nn.Module):
    """SiamMask: ``backbone`` -> ``neck`` (layer3) -> ``rpn_head`` and ``mask_head``; ``refine_head``.

    Inputs are N x 3 x S x S float, BGR 0-255. Stateless: :meth:`template` returns the correlation
    kernels, :meth:`track` the head outputs plus what :meth:`refine` needs.
    """

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.backbone = build_backbone(config.backbone, **config.backbone_kwargs)
        channels = list(self.backbone.out_channels)
        if len(channels) != 4 or len(config.neck_in) != 1 or config.neck_in[0] != channels[3]:
            raise ConfigError(
                "SiamMask: expected used_layers [0, 1, 2, 3] and one neck level on layer3 "
                f"({channels[-1]} channels), got backbone channels {channels}, neck_in {list(config.neck_in)}"
            )
        c = config.head_channels
        if config.neck_out[0] != c:
            raise ConfigError(f"SiamMask: neck_out {list(config.neck_out)} must equal head_channels {c}")
        self.neck = AdjustAllLayer(config.neck_in, config.neck_out)
        self.rpn_head = DepthwiseRPN(config.anchor_num, c, c)
        self.mask_head = MaskCorr(c, c, COARSE_SIZE * COARSE_SIZE)
        self.refine_head = Refine(channels[:3], c, width_mult=channels[0] / 64)

    def template(self, z: torch.Tensor) -> tuple[Any, torch.Tensor]:
        """Template crop N x 3 x 127 x 127 -> (RPN kernels, mask kernel), the per-sequence state."""
        zf = self.neck(self.backbone(z)[-1])
        return self.rpn_head.kernels(zf), self.mask_head.kernel(zf)

    def track(self, x: torch.Tensor, kernels: tuple[Any, torch.Tensor]) -> dict[str, Any]:
        """Search crop -> ``cls`` N x 2A x S x S, ``loc`` N x 4A x S x S, ``corr`` N x C x S x S (the mask
        correlation feature) and ``features`` (the stem, layer1 and layer2 maps the refine reads)."""
        feats = self.backbone(x)
        xf = self.neck(feats[-1])
        cls, loc = self.rpn_head.forward_with_kernels(kernels[0], xf)
        corr = self.mask_head.correlation(kernels[1], xf)
        return {"cls": cls, "loc": loc, "corr": corr, "features": list(feats[:-1])}

    def refine(self, outputs: dict[str, Any], row: int, col: int, batch: int = 0) -> torch.Tensor:
        """Mask logits 1 x 127^2 at location (row, col) of :meth:`track`'s outputs."""
        pos = torch.tensor([[batch, row, col]], dtype=torch.int64)
        return self.refine_head(outputs["features"], outputs["corr"], pos)

    def forward(
        self, z: torch.Tensor, x: torch.Tensor, positions: torch.Tensor | None = None
    ) -> dict[str, Any]:
        """Training form: :meth:`track`'s outputs, ``coarse`` (N x 3969 x S x S, the mask head's logits)
        and, for ``positions`` (K x 3 int64: batch, row, col), ``mask`` (K x 127^2 refined logits)."""
        out = self.track(x, self.template(z))
        out["coarse"] = self.mask_head.head(out["corr"])
        if positions is not None:
            out["mask"] = self.refine_head(out["features"], out["corr"], positions)
        return out


# -- the mask geometry (pure functions) ------------------------------------------------------------------
def mask_to_frame(
    center: np.ndarray,
    s_x: int,
    row: int,
    col: int,
    params: RPNParams,
    frame_hw: tuple[int, int],
    official: bool = False,
) -> np.ndarray:
    """2 x 3 float64 affine mapping mask pixel (u, v) to frame pixel coordinates (for ``cv2.warpAffine``).

    The mask of location (row, col) covers search-crop pixels from ((col, row) - base_size / 2) * stride,
    1:1; the search crop is the ``s_x``-px frame window around ``center`` (the centre before this
    frame's update) resized to ``instance_size``.

    Default: the window the crop really cut (:func:`nighttrack.crop.crop_window`) and pixel-centre
    resize alignment, x = xmin - 0.5 + (q + 0.5) * s_x / instance for search pixel q.
    ``official=True``: pysot's arithmetic, quirks included: the window starts at cx - s_x / 2 (not the
    crop's rounded xmin, and no half-pixel alignment), and ``_crop_back`` scales by (W - 1) / W and
    (H - 1) / H (its ``(out_sz - 1) / bbox[2]``), shrinking the mask towards the frame origin by up to
    1 px at the far edge.
    """
    h, w = frame_hw
    p = params
    s = s_x / p.instance_size
    if official:
        sub_x = center[0] - s_x / 2 + (col - p.base_size / 2) * p.stride * s
        sub_y = center[1] - s_x / 2 + (row - p.base_size / 2) * p.stride * s
        s2 = MASK_SIZE / (s * p.exemplar_size)
        back = (-sub_x * s2, -sub_y * s2, w * s2, h * s2)
        a = (w - 1) / back[2]
        b = (h - 1) / back[3]
        return np.array([[a, 0, -a * back[0]], [0, b, -b * back[1]]], np.float64)
    xmin, ymin, _, _ = crop_window(center, s_x)
    tx = xmin - 0.5 + ((col - p.base_size / 2) * p.stride + 0.5) * s
    ty = ymin - 0.5 + ((row - p.base_size / 2) * p.stride + 0.5) * s
    return np.array([[s, 0, tx], [0, s, ty]], np.float64)


def mask_polygon(mask: np.ndarray, threshold: float, min_area: float) -> np.ndarray | None:
    """4 x 2 float32 corners of the minimum-area rectangle of the largest external contour of
    ``mask > threshold`` (pixel-centre coordinates), or ``None`` if no contour's area exceeds ``min_area``."""
    binary = (mask > threshold).astype(np.uint8)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    areas = [cv2.contourArea(c) for c in contours]
    best = int(np.argmax(areas))
    if areas[best] <= min_area:
        return None
    return cv2.boxPoints(cv2.minAreaRect(contours[best].reshape(-1, 2)))


def box_corners(center: np.ndarray, size: np.ndarray, official: bool = False) -> np.ndarray:
    """The polygon of an axis-aligned box: official, pysot's ``cxy_wh_2_rect`` corners (cx -+ w / 2);
    default, the corner pixel centres of our box (x = cx - (w - 1) / 2 ... x + w - 1), which
    :func:`polygon_box` turns back into the same box."""
    (cx, cy), (w, h) = center, size
    if official:
        x, y, x2, y2 = cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2
    else:
        x, y = cx - (w - 1) / 2, cy - (h - 1) / 2
        x2, y2 = x + w - 1, y + h - 1
    return np.array([[x, y], [x2, y], [x2, y2], [x, y2]], np.float64)


def polygon_box(polygon: np.ndarray) -> Box | None:
    """A 4-corner polygon as (x, y, w, h): pysot's ``get_axis_aligned_bbox`` (mean centre; the bounds
    scaled so the area equals the polygon's side product; +1 px because the corners are pixel centres),
    then x = cx - (w - 1) / 2 as pysot's test script does; ``None`` for a degenerate polygon."""
    pts = np.asarray(polygon, np.float64).reshape(4, 2)
    cx, cy = pts[:, 0].mean(), pts[:, 1].mean()
    x1, x2 = pts[:, 0].min(), pts[:, 0].max()
    y1, y2 = pts[:, 1].min(), pts[:, 1].max()
    a1 = np.linalg.norm(pts[0] - pts[1]) * np.linalg.norm(pts[1] - pts[2])
    a2 = (x2 - x1) * (y2 - y1)
    if not a2 > 0 or not np.isfinite(a1):
        return None
    s = np.sqrt(a1 / a2)
    w, h = s * (x2 - x1) + 1, s * (y2 - y1) + 1
    return (float(cx - (w - 1) / 2), float(cy - (h - 1) / 2), float(w), float(h))


class SiamMaskTracker(SiamRPNTracker):
    """SiamMask with pysot's post-processing; see the module docstring.

    After each :meth:`track`: ``rpn_box`` (x, y, w, h, the RPN box), ``mask`` (H x W float32 mask
    probabilities in the frame), ``polygon`` (4 x 2 corners, frame px) and ``mask_found`` (whether
    the polygon came from the mask).

    Args:
        net: a :class:`SiamMaskModel`.
        params: :class:`MaskParams`.
        official: reproduce the official numerics (``half_pixel``, ``avg_truncate``, the mask geometry of
            :func:`mask_to_frame`, the polygon fallback of :func:`box_corners`).
        preprocess, device, precision, names: see :class:`~nighttrack.trackers.base.SiameseTracker`.
    """

    name = "siammask"

    def __init__(
        self,
        net,
        params: MaskParams,
        preprocess=None,
        device="cpu",
        precision="auto",
        official=False,
        **names: Any,
    ):
        if params.box_mode not in BOX_MODES:
            raise ConfigError(
                f"siammask box_mode: expected one of {', '.join(BOX_MODES)}, got {params.box_mode!r}"
            )
        super().__init__(net, params, preprocess, device, precision, official, **names)
        self.rpn_box: Box | None = None
        self.mask: np.ndarray | None = None
        self.polygon: np.ndarray | None = None
        self.mask_found = False

    def _track(self, frame: np.ndarray) -> TrackResult:
        p = self.params
        center = self.center.copy()
        s_x = round(
            context_size(self.size[0], self.size[1], p.context_amount) * (p.instance_size / p.exemplar_size)
        )
        out, scale_z = self._search(frame)
        self._check_map(out["cls"])
        score = decode_scores(out["cls"])
        self.last_response = score.reshape(-1, self.score_size, self.score_size).max(axis=0)  # best anchor
        pred = decode_boxes(out["loc"], self.anchors)
        penalty = size_penalty(self.size, pred[2], pred[3], scale_z, p.penalty_k)
        pscore = penalty * score * (1 - p.window_influence) + self.window * p.window_influence
        best = int(np.argmax(pscore))
        if not np.isfinite(pscore[best]):
            return DEGENERATE
        bbox = pred[:, best] / scale_z
        lr = penalty[best] * score[best] * p.lr
        cx, cy = bbox[0] + self.center[0], bbox[1] + self.center[1]
        width = self.size[0] * (1 - lr) + bbox[2] * lr
        height = self.size[1] * (1 - lr) + bbox[3] * lr
        if not np.isfinite([cx, cy, width, height]).all():
            return DEGENERATE
        img_h, img_w = frame.shape[:2]
        self.center = np.array([max(0.0, min(float(cx), img_w)), max(0.0, min(float(cy), img_h))])
        self.size = np.array(
            [max(float(MIN_SIDE), min(float(width), img_w)), max(float(MIN_SIDE), min(float(height), img_h))]
        )
        self.rpn_box = self.last_box()

        _, row, col = np.unravel_index(best, (self.anchor_num, self.score_size, self.score_size))
        logits = self.net.refine(out, int(row), int(col))
        prob = torch.sigmoid(logits.float()).reshape(MASK_SIZE, MASK_SIZE).cpu().numpy()
        affine = mask_to_frame(center, s_x, int(row), int(col), p, (img_h, img_w), self.official)
        self.mask = cv2.warpAffine(
            prob,
            affine,
            (img_w, img_h),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        polygon = mask_polygon(self.mask, p.mask_threshold, p.min_mask_area)
        self.mask_found = polygon is not None
        self.polygon = polygon if polygon is not None else box_corners(self.center, self.size, self.official)
        box = self.rpn_box
        if p.box_mode == "rotated" and (self.mask_found or self.official):
            box = polygon_box(self.polygon) or box
        return TrackResult(box, float(score[best]))
