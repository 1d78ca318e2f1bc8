"""SiamGAT (ohhhyeahhh/SiamGAT, ``siamgat_googlenet``): GoogLeNet, graph attention, CAR head.

Network (:class:`SiamGATModel`, top-level keys ``backbone.``, ``car_head.``, ``attention.`` as in the
official ``ModelBuilder``): the template crop (127) and its box give a masked 13 x 13 map
(:mod:`.backbones.googlenet`), the search crop (287) a 25 x 25 map; the graph attention union
(:mod:`.heads.gat`) fuses them and SiamCAR's CAR head (:class:`.heads.CARHead`, same keys) gives
``cls`` / ``loc`` (ltrb px) / ``cen``.

Tracker (:class:`SiamGATTracker`): SiamCAR's two-pass peak search on bicubic-upsampled maps with
SiamGAT's own numbers: 0.05 added to the foreground probability, the coarse cell taken as
round(u / (upsize / (S - 1))) and clipped to [0, S - 1], the fine peak mapped to the crop by
``offset`` 45 (feature k sits at crop pixel 8 k + 45), the per-dataset ``lr`` / ``penalty_k`` /
``window_influence`` rows as presets. Quirks reproduced with ``official=True``: ``half_pixel``,
``avg_truncate``, ``gat_score_size`` (score_size from the preset, not derived), ``gat_coarse_scale``
(upsize / (S - 1) = 8.04 instead of the stride 8). Never reproduced: the NumPy 2 ``ndarray.ptp`` crash
and the CUDA-only calls. See ``docs/trackers.md`` (SiamGAT).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import torch
from torch import nn

from nighttrack.config import in_range
from nighttrack.crop import context_size
from nighttrack.errors import ConfigError
from nighttrack.types import Box, TrackResult

from .backbones import build_backbone
from .base import SiameseTracker
from .heads import CARHead, GraphAttentionUnion
from .models import ModelConfig
from .siamcar import decode_car, refine_peak
from .siamrpn import DEGENERATE, size_penalty


@dataclass(frozen=True)
class GATParams:
    """SiamGAT test-time hyperparameters (``cfg.TRACK``; ``lr``, ``penalty_k``, ``window_influence``
    are set from one ``cfg.HP_SEARCH`` row per benchmark by the official test script).

    Attributes:
        exemplar_size: template crop side in px (127).
        instance_size: search crop side in px (287).
        score_size: the map side as the official tracker takes it (``TRACK.SCORE_SIZE`` 25); ours
            derives (instance - exemplar) // stride + 1 + base_size unless ``official`` is set.
        base_size: what the derivation adds (4 for the GoogLeNet maps cropped by 4 per side:
            25 at 287, 21 at 255).
        context_amount: context margin as a fraction of (w + h) (0.5).
        stride: map stride in px (8).
        offset: crop pixel of map cell 0 (``TRACK.OFFSET`` 45: 8 * crop_pad 4 + 13).
        region_s, region_l: fractions of the exemplar size bounding the coarse ltrb (0.1, 0.44).
        hanming: mix the Hann window into the coarse score.
        cls_bias: added to the foreground probability before everything else (0.05, the official
            ``_convert_cls``); it also raises the size update rate.
        lr: size update rate in [0, 1] (``TRACK.LR`` 0.4; per-dataset rows in the presets).
        penalty_k: scale/ratio change penalty, >= 0 (``TRACK.PENALTY_K`` 0.04).
        window_influence: Hann window weight in [0, 1] (``TRACK.WINDOW_INFLUENCE`` 0.44).
    """

    exemplar_size: int = 127
    instance_size: int = 287
    score_size: int = 25
    base_size: int = 4
    context_amount: float = 0.5
    stride: int = 8
    offset: int = 45
    region_s: float = 0.1
    region_l: float = 0.44
    hanming: bool = True
    cls_bias: float = 0.05
    lr: float = field(default=0.4, metadata=in_range(0, 1))
    penalty_k: float = field(default=0.04, metadata=in_range(0, None))
    window_influence: float = field(default=0.44, metadata=in_range(0, 1))

    @property
    def derived_score_size(self) -> int:
        """(instance - exemplar) // stride + 1 + base_size: 25 at 287, 21 at 255."""
        return (self.instance_size - self.exemplar_size) // self.stride + 1 + self.base_size


class SiamGATModel(nn.Module):
    """SiamGAT: ``backbone`` (GoogLeNet, template masked by its box) -> ``attention`` -> ``car_head``.

    ``model.head_channels`` is the width of the attention and the CAR head (256; the backbone's
    ``out_channels`` must equal it). Inputs N x 3 x S x S float, BGR, 0-255.
    """

    def __init__(self, config: ModelConfig):
        super().__init__()
        if config.head != "car":
            raise ConfigError(f"SiamGAT head: expected 'car', got {config.head!r}")
        self.config = config
        self.backbone = build_backbone(config.backbone, **config.backbone_kwargs)
        width = config.head_channels
        if getattr(self.backbone, "out_channels", width) != width:
            raise ConfigError(
                f"SiamGAT: the backbone gives {self.backbone.out_channels} channels but head_channels is "
                f"{width}; set backbone_kwargs.out_channels to it"
            )
        self.car_head = CARHead(width)
        self.attention = GraphAttentionUnion(width, width)

    def template(self, z: torch.Tensor, roi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Template crop N x 3 x 127 x 127 and its box ``roi`` N x 4 (x1, y1, x2, y2 crop px) -> the
        attention's template state (support and message maps), kept for the sequence."""
        return self.attention.template(self.backbone(z, roi))

    def track(self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Search crop -> ``cls`` N x 2 x s x s, ``loc`` N x 4 x s x s (ltrb px), ``cen`` N x 1 x s x s."""
        cls, loc, cen = self.car_head(self.attention.fuse(state, self.backbone(x)))
        return {"cls": cls, "loc": loc, "cen": cen}

    def forward(self, z: torch.Tensor, x: torch.Tensor, roi: torch.Tensor) -> dict[str, torch.Tensor]:
        """Training form: template batch, search batch, template boxes N x 4 (x1, y1, x2, y2)."""
        return self.track(x, self.template(z, roi))


def template_roi(w: float, h: float, s_z: float, exemplar_size: int) -> np.ndarray:
    """The init box in the template crop: 1 x 4 (x1, y1, x2, y2) px, float64, centred on (E - 1) / 2.

    ``w``, ``h``: the init box size in frame px; ``s_z``: the (rounded) template window side in px.
    """
    scale = exemplar_size / s_z
    c = (exemplar_size - 1) / 2
    return np.array([[c - w * scale / 2, c - h * scale / 2, c + w * scale / 2, c + h * scale / 2]])


def _clip(v: float, lo: float, hi: float) -> float:
    return max(lo, min(v, hi))


class SiamGATTracker(SiameseTracker):
    """SiamGAT with the official post-processing (quirks listed in the module docstring).

    Args:
        net: a :class:`SiamGATModel`.
        params: :class:`GATParams` (one per-dataset preset).
        official: reproduce the official quirks.
        names: ``variant``, ``preset``, ``channels_last`` (see
            :class:`~nighttrack.trackers.base.SiameseTracker`).

    The score reported is the foreground probability at the chosen position (``cls_bias`` removed,
    in [0, 1]); the official tracker returns none.
    """

    name = "siamgat"

    def __init__(
        self,
        net,
        params: GATParams,
        preprocess=None,
        device="cpu",
        precision="auto",
        official=False,
        **names: Any,
    ):
        super().__init__(net, preprocess, device, precision, official, **names)
        self.params = params
        self.score_size = params.score_size if official else params.derived_score_size
        h = np.hanning(self.score_size)
        self.window = np.outer(h, h)
        self.upsize = (self.score_size - 1) * params.stride + 1
        # coarse cell of an upsampled index u: round(u / scale_score)
        official_scale = self.upsize / (self.score_size - 1)
        self.scale_score = official_scale if official else (self.upsize - 1) / (self.score_size - 1)

    def _init(self, frame: np.ndarray, box: Box) -> None:
        """pysot's init, plus the box in the template crop for the backbone's mask."""
        x, y, w, h = box
        p = self.params
        self.center = np.array([x + (w - 1) / 2, y + (h - 1) / 2])
        self.size = np.array([w, h], dtype=np.float64)
        s_z = round(context_size(w, h, p.context_amount))
        z = self.crop(frame, self.center, p.exemplar_size, s_z, "template")
        roi = torch.from_numpy(template_roi(w, h, s_z, p.exemplar_size)).to(self.device)
        self.template_features = self.net.template(z, roi)
        self._last = (self.center.copy(), self.size.copy())

    def response_origin(self, cells: int) -> float:
        """Map cell k sits at crop pixel ``offset + stride * k`` (SiamGAT's fixed grid, 45 at 287)."""
        return float(self.params.offset)

    def _track(self, frame: np.ndarray) -> TrackResult:
        p = self.params
        out, scale_z = self._search(frame)
        s = self.score_size
        self._check_map(out["cls"], f"score_size is {s}; set score_size = (instance - 127) // 8 + 5")
        cls, cen, lrtbs = decode_car(out, self.official)
        cls = cls + np.float32(p.cls_bias)
        self.last_response = cls * cen  # the foreground score, before the penalty and the window

        penalty = size_penalty(self.size, lrtbs[0] + lrtbs[2], lrtbs[1] + lrtbs[3], scale_z, p.penalty_k)
        p_score = penalty * cls * cen
        if not np.isfinite(p_score).all():
            return DEGENERATE
        if p.hanming:
            hp_score = p_score * (1 - p.window_influence) + self.window * p.window_influence
        else:
            hp_score = p_score
        up = (self.upsize, self.upsize)
        hp_up = cv2.resize(hp_score, up, interpolation=cv2.INTER_CUBIC)
        p_up = cv2.resize(p_score, up, interpolation=cv2.INTER_CUBIC)
        cls_up = cv2.resize(cls, up, interpolation=cv2.INTER_CUBIC)
        lrtbs_hw = np.ascontiguousarray(lrtbs.transpose(1, 2, 0))
        lrtbs_up = cv2.resize(lrtbs_hw, up, interpolation=cv2.INTER_CUBIC)

        # coarse peak on the windowed score; its cell's ltrb (clipped, halved) bounds the fine search
        r_hp, c_hp = np.unravel_index(int(hp_up.argmax()), hp_up.shape)
        r = int(_clip(int(round(r_hp / self.scale_score)), 0, s - 1))
        c = int(_clip(int(round(c_hp / self.scale_score)), 0, s - 1))
        lo, hi = int(p.region_s * p.exemplar_size), int(p.region_l * p.exemplar_size)
        region = lrtbs_hw[r, c]
        # the fine step as SiamCAR's, with SiamGAT's fixed grid (cell k at offset + stride k)
        peak = refine_peak(
            self, frame, p_up, cls_up, lrtbs_up, (r_hp, c_hp), region, (lo, hi), p.offset, scale_z
        )
        if peak is None:
            return DEGENERATE
        score = float(np.clip(cls_up[peak] - p.cls_bias, 0.0, 1.0))
        return TrackResult(self.last_box(), score)
