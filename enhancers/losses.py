"""Zero-reference losses of the official training code (specs/enhancers.md §1.3 and §3.2).

All losses take N x 3 x H x W float RGB tensors in [0, 1] (curve maps: N x C x H x W) and return a
scalar tensor. Weights are applied by :class:`DCELoss` / :class:`DarkLighterLoss`, with the values of
the official code (not of the papers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

#: Pool size of the spatial-consistency loss (official 4 x 4 average pooling).
SPA_POOL = 4


def _direction_kernels(device: torch.device, dtype: torch.dtype) -> torch.Tensor:
    """Four 3x3 kernels (left, right, up, down), each the centre minus one neighbour; 4 x 1 x 3 x 3."""
    k = torch.zeros(4, 1, 3, 3, device=device, dtype=dtype)
    k[:, 0, 1, 1] = 1.0
    k[0, 0, 1, 0] = -1.0  # left
    k[1, 0, 1, 2] = -1.0  # right
    k[2, 0, 0, 1] = -1.0  # up
    k[3, 0, 2, 1] = -1.0  # down
    return k


def spatial_consistency_loss(enhanced: torch.Tensor, original: torch.Tensor) -> torch.Tensor:
    """L_spa: neighbour differences of the 4x4-pooled grey images should not change.

    Grey = channel mean; differences to the 4 neighbours with zero padding 1; the loss is the mean
    over positions of the sum over directions of the squared change. Symmetric in its arguments.
    """
    k = _direction_kernels(enhanced.device, enhanced.dtype)
    a = F.avg_pool2d(original.mean(1, keepdim=True), SPA_POOL)
    b = F.avg_pool2d(enhanced.mean(1, keepdim=True), SPA_POOL)
    d = F.conv2d(a, k, padding=1) - F.conv2d(b, k, padding=1)
    return d.pow(2).sum(1).mean()


def exposure_loss(enhanced: torch.Tensor, level: float = 0.6, patch: int = 16) -> torch.Tensor:
    """L_exp: mean squared distance of the ``patch`` x ``patch`` grey means to the level ``level``."""
    pooled = F.avg_pool2d(enhanced.mean(1, keepdim=True), patch)
    return (pooled - level).pow(2).mean()


def color_constancy_loss(enhanced: torch.Tensor, eps: float = 0.0) -> torch.Tensor:
    """L_col: per image, k = sqrt(D_rg^2 + D_rb^2 + D_gb^2) of the squared channel-mean differences.

    ``eps`` is added under the square root. The official code has none (``eps=0``), which gives NaN
    gradients on a grey image (all channel means equal); the trainer's default adds a tiny one.
    """
    m = enhanced.mean((2, 3))
    mr, mg, mb = m[:, 0], m[:, 1], m[:, 2]
    d_rg, d_rb, d_gb = (mr - mg).pow(2), (mr - mb).pow(2), (mb - mg).pow(2)
    return torch.sqrt(d_rg.pow(2) + d_rb.pow(2) + d_gb.pow(2) + eps).mean()


def illumination_smoothness_loss(maps: torch.Tensor, double: bool = True) -> torch.Tensor:
    """L_tv on curve maps: (sum dv^2 / ((H-1) W) + sum dh^2 / (H (W-1))) / N, times 2 when ``double``.

    DCE++ has the internal factor 2 (``double=True``); DarkLighter's variant has none.
    """
    n, _, h, w = maps.shape
    dv = (maps[:, :, 1:, :] - maps[:, :, :-1, :]).pow(2).sum() / ((h - 1) * w)
    dh = (maps[:, :, :, 1:] - maps[:, :, :, :-1]).pow(2).sum() / (h * (w - 1))
    return (2.0 if double else 1.0) * (dv + dh) / n


@dataclass(frozen=True)
class DCELossWeights:
    """Weights of the DCE++ total loss (official code values; the paper's differ)."""

    tv: float = 1600.0
    spa: float = 1.0
    col: float = 5.0
    exp: float = 10.0
    exposure_level: float = 0.6
    exposure_patch: int = 16
    col_eps: float = 1e-12


class DCELoss(nn.Module):
    """Total DCE++ loss: tv * L_tv(r) + spa * L_spa + col * L_col + exp * L_exp.

    ``forward(enhanced, original, maps)`` returns ``(total, parts)`` with the unweighted parts by name.
    """

    def __init__(self, weights: DCELossWeights | None = None):
        super().__init__()
        self.w = weights or DCELossWeights()

    def forward(
        self, enhanced: torch.Tensor, original: torch.Tensor, maps: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        w = self.w
        parts = {
            "tv": illumination_smoothness_loss(maps, double=True),
            "spa": spatial_consistency_loss(enhanced, original),
            "col": color_constancy_loss(enhanced, eps=w.col_eps),
            "exp": exposure_loss(enhanced, w.exposure_level, w.exposure_patch),
        }
        total = w.tv * parts["tv"] + w.spa * parts["spa"] + w.col * parts["col"] + w.exp * parts["exp"]
        return total, parts


def darklighter_color_loss(enhanced: torch.Tensor) -> torch.Tensor:
    """DarkLighter's colour loss: squared pairwise differences of the per-channel L2 norms, / (H W)."""
    h, w = enhanced.shape[-2:]
    norms = enhanced.flatten(2).norm(dim=2)  # N x 3
    r, g, b = norms[:, 0], norms[:, 1], norms[:, 2]
    return ((r - g).pow(2) + (r - b).pow(2) + (g - b).pow(2)).mean() / (h * w)


def centre_weight_map(grid: int, device: torch.device, dtype: torch.dtype) -> torch.Tensor:
    """The fixed grid x grid map log(e + d), d = distance index from the border (0 at the border)."""
    idx = torch.arange(grid, device=device)
    d = torch.minimum(
        torch.minimum(idx[:, None], idx[None, :]),
        torch.minimum(grid - 1 - idx[:, None], grid - 1 - idx[None, :]),
    )
    return torch.log(math.e + d.to(dtype))


def centre_exposure_loss(enhanced: torch.Tensor, level: float = 0.6, patch: int = 16) -> torch.Tensor:
    """DarkLighter's L_cen: exposure loss on patch means weighted by :func:`centre_weight_map`."""
    pooled = F.avg_pool2d(enhanced.mean(1, keepdim=True), patch)
    gh, gw = pooled.shape[-2:]
    weight = centre_weight_map(max(gh, gw), enhanced.device, enhanced.dtype)[:gh, :gw]
    return ((pooled - level).pow(2) * weight).mean()


@dataclass(frozen=True)
class DarkLighterLossWeights:
    """Weights of the DarkLighter loss (official values). ``perc`` needs VGG16 weights, not available
    offline, so it is 0 here (documented deviation)."""

    tv: float = 1600.0
    color: float = 50.0
    cen: float = 10.0
    noise: float = 50.0
    perc: float = 0.0
    exposure_level: float = 0.6
    exposure_patch: int = 16


class DarkLighterLoss(nn.Module):
    """DarkLighter total loss without the perceptual term: tv * TV(1+r) + color + cen + noise.

    ``forward(enhanced, original, gain, offset)`` with ``gain`` = 1 + r and ``offset`` = n (N x 8 x H x W).
    """

    def __init__(self, weights: DarkLighterLossWeights | None = None):
        super().__init__()
        self.w = weights or DarkLighterLossWeights()

    def forward(
        self, enhanced: torch.Tensor, original: torch.Tensor, gain: torch.Tensor, offset: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        w = self.w
        parts = {
            "tv": illumination_smoothness_loss(gain, double=False),
            "color": darklighter_color_loss(enhanced),
            "cen": centre_exposure_loss(enhanced, w.exposure_level, w.exposure_patch),
            "noise": offset.pow(2).sum((2, 3)).mean() if offset.numel() else enhanced.new_zeros(()),
        }
        total = (
            w.tv * parts["tv"] + w.color * parts["color"] + w.cen * parts["cen"] + w.noise * parts["noise"]
        )
        return total, parts
