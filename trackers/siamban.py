"""SiamBAN (hqucv/siamban, ``siamban_r50_l234``; trackers.md §2.10): network, parameters, tracker maths.

The network is pysot's atrous ResNet-50 (layers 2-4) -> ``AdjustAllLayer`` neck -> :class:`MultiBAN`
head, with the official top-level names ``backbone.``, ``neck.``, ``head.``. The tracker is
anchor-free: each cell of the S x S map is a *point* (px offset from the search-patch centre, on
pysot's grid -(S // 2) * stride + stride * k) and predicts the distances (l, t, r, b) to the box sides;
the box is (point - l, point - t, point + r, point + b), taken to centre form. Then pysot's steps:
scale/ratio penalty, Hann window, best point, lr = penalty * score * LR, clip (min side 10).

Quirks reproduced with ``official=True`` (the shared ones of
:class:`~nighttrack.trackers.base.SiameseTracker`): ``half_pixel`` (box out as cx - w / 2 while the
centre came in as x + (w - 1) / 2) and ``avg_truncate`` (padding colour truncated). Never
reproduced: the CUDA-only loading and crop (``load_pretrain`` maps to ``torch.cuda.current_device()``,
``get_subwindow`` moves the crop to the GPU when ``cfg.CUDA``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from nighttrack.config import in_range
from nighttrack.errors import ConfigError
from nighttrack.types import TrackResult

from .backbones import build_backbone
from .base import SiameseTracker
from .heads.ban import MultiBAN
from .models import ModelConfig
from .neck import AdjustAllLayer
from .siamrpn import decode_scores, penalised_update


@dataclass(frozen=True)
class BANParams:
    """SiamBAN test-time hyperparameters (``cfg.TRACK`` / ``cfg.POINT`` of ``siamban/core/config.py``).

    The defaults are that file's; the ``siamban_r50_l234`` configs override penalty_k, window_influence
    and lr per benchmark (the presets in ``presets/siamban.yaml``).

    Attributes:
        exemplar_size: template crop side in px (127).
        instance_size: search crop side in px (255).
        base_size: added to the score size (8 for ResNet-50: 25 x 25 at 255, 29 x 29 at 287).
        context_amount: context margin as a fraction of (w + h) (0.5).
        penalty_k: scale/ratio change penalty strength (>= 0).
        window_influence: weight of the cosine (Hann) window in [0, 1].
        lr: box-size update rate in [0, 1].
        stride: point stride in px (``POINT.STRIDE``, 8).
    """

    exemplar_size: int = 127
    instance_size: int = 255
    base_size: int = 8
    context_amount: float = 0.5
    penalty_k: float = field(default=0.14, metadata=in_range(0, None))
    window_influence: float = field(default=0.45, metadata=in_range(0, 1))
    lr: float = field(default=0.30, metadata=in_range(0, 1))
    stride: int = 8

    @property
    def score_size(self) -> int:
        """(instance - exemplar) // stride + 1 + base_size (25 at 255)."""
        return (self.instance_size - self.exemplar_size) // self.stride + 1 + self.base_size


class SiamBANModel(nn.Module):
    """SiamBAN ``ModelBuilder``: ``backbone`` -> optional ``neck`` -> ``head`` (:class:`MultiBAN`).

    ``config.head`` must be ``multiban``; the levels are the neck's outputs (``neck_out``), or one level
    of ``head_channels`` for a backbone without a neck (tests). ``weighted`` as in the official config.
    """

    def __init__(self, config: ModelConfig):
        super().__init__()
        if config.head != "multiban":
            raise ConfigError(f"SiamBAN head: expected 'multiban', got {config.head!r}")
        self.config = config
        self.backbone = build_backbone(config.backbone, **config.backbone_kwargs)
        if config.neck_in:
            self.neck = AdjustAllLayer(config.neck_in, config.neck_out)
        levels = config.neck_out if config.neck_in else (config.head_channels,)
        self.head = MultiBAN(levels, 2, config.weighted)

    def features(self, img: torch.Tensor) -> list[torch.Tensor]:
        f = self.backbone(img)
        f = self.neck(f) if hasattr(self, "neck") else f
        return list(f) if isinstance(f, (list, tuple)) else [f]

    def template(self, z: torch.Tensor) -> list:
        """Template crop N x 3 x 127 x 127 -> the correlation kernels (the per-sequence state)."""
        return self.head.kernels(self.features(z))

    def track(self, x: torch.Tensor, kernels: list) -> dict[str, torch.Tensor]:
        """Search crop N x 3 x S x S -> ``cls`` N x 2 x s x s logits, ``loc`` N x 4 x s x s (ltrb px)."""
        cls, loc = self.head.forward_with_kernels(kernels, self.features(x))
        return {"cls": cls, "loc": loc}

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """Training form: template and search batches together."""
        return self.track(x, self.template(z))


def grid_points(score_size: int, stride: int) -> np.ndarray:
    """(S * S) x 2 float32 (x, y) point offsets from the search-patch centre, in (row, col) order."""
    offsets = (np.arange(score_size) * stride - (score_size // 2) * stride).astype(np.float32)
    yy, xx = np.meshgrid(offsets, offsets, indexing="ij")
    return np.stack([xx.reshape(-1), yy.reshape(-1)], axis=1)


def decode_points(loc: torch.Tensor, points: np.ndarray) -> np.ndarray:
    """1 x 4 x S x S (l, t, r, b) -> 4 x (S*S) float32 (cx, cy, w, h) in search-patch px around its centre."""
    ltrb = loc.float()[0].reshape(4, -1).cpu().numpy()
    x1 = points[:, 0] - ltrb[0]
    y1 = points[:, 1] - ltrb[1]
    x2 = points[:, 0] + ltrb[2]
    y2 = points[:, 1] + ltrb[3]
    return np.stack([(x1 + x2) * 0.5, (y1 + y2) * 0.5, x2 - x1, y2 - y1])


class SiamBANTracker(SiameseTracker):
    """SiamBAN with the official post-processing (see the module docstring).

    Args:
        net: a :class:`SiamBANModel`.
        params: the test-time hyperparameters.
        official: reproduce ``half_pixel`` and ``avg_truncate``; the default returns cx - (w - 1) / 2
            (a still target keeps its box) and rounds the padding colour.
        preprocess, device, precision, names (``variant``, ``preset``, ``channels_last``): see
            :class:`~nighttrack.trackers.base.SiameseTracker`.
    """

    name = "siamban"

    def __init__(
        self,
        net,
        params: BANParams,
        preprocess=None,
        device="cpu",
        precision="auto",
        official=False,
        **names: Any,
    ):
        super().__init__(net, preprocess, device, precision, official, **names)
        self.params = params
        self.score_size = params.score_size
        self.points = grid_points(self.score_size, params.stride)
        h = np.hanning(self.score_size)
        self.window = np.outer(h, h).reshape(-1)

    def _track(self, frame: np.ndarray) -> TrackResult:
        out, scale_z = self._search(frame)
        self._check_map(out["cls"])
        score = decode_scores(out["cls"])
        self.last_response = score.reshape(self.score_size, self.score_size)  # foreground, before penalty
        pred = decode_points(out["loc"], self.points)

        return penalised_update(self, frame, score, pred, scale_z)  # pysot's, on points
