"""SiamBAN's box-adaptive heads (hqucv/siamban ``models/head/ban.py``; trackers.md §2.10).

Outputs for one pair: ``cls`` B x 2 x S x S logits (channel 0 background, 1 foreground) and ``loc``
B x 4 x S x S distances (l, t, r, b) in search-patch px from each point to the box sides, always
positive: ``exp(loc_scale[level] * raw)`` per level, before the levels are fused. Flattening runs
(row, col).

Keys (``head.`` in the official file): ``box{2,3,4}.{cls,loc}.{conv_kernel,conv_search,head}.*``
(each a pysot :class:`~nighttrack.trackers.heads.rpn.DepthwiseXCorr`), ``cls_weight`` and
``loc_weight`` (3, only when weighted) and ``loc_scale`` (3, always).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from .rpn import DepthwiseRPN, DepthwiseXCorr


class DepthwiseBAN(DepthwiseRPN):
    """One level: ``cls`` (``cls_out_channels``) and ``loc`` (4) DepthwiseXCorr branches, no exp.

    The same module layout as a one-anchor :class:`DepthwiseRPN` (so the fast network fuses it too);
    the official class returns the raw ``loc``: the exp lives in :class:`MultiBAN`.
    """

    def __init__(self, in_channels: int = 256, hidden: int = 256, cls_out_channels: int = 2):
        nn.Module.__init__(self)
        self.cls = DepthwiseXCorr(in_channels, hidden, cls_out_channels)
        self.loc = DepthwiseXCorr(in_channels, hidden, 4)


def fuse_levels(outs: Sequence[torch.Tensor], weight: torch.Tensor | None) -> torch.Tensor:
    """Mean of the per-level maps, or their sum weighted by ``softmax(weight)`` (one weight per level)."""
    if weight is None:
        return sum(outs) / len(outs)
    w = F.softmax(weight, 0)
    return sum(o * w[i] for i, o in enumerate(outs))


class MultiBAN(nn.Module):
    """Levels ``box2``, ``box3``, ... ; loc = exp(``loc_scale[i]`` * raw loc) per level, then fusion.

    Args:
        in_channels: channels per level (also each level's hidden width, as in the official code).
        cls_out_channels: 2 (softmax, the released configs) or 1 (sigmoid).
        weighted: fuse by softmax(``cls_weight``) / softmax(``loc_weight``) instead of the mean.
    """

    def __init__(self, in_channels: Sequence[int], cls_out_channels: int = 2, weighted: bool = False):
        super().__init__()
        self.weighted = weighted
        self.levels = len(in_channels)
        for i, c in enumerate(in_channels):
            self.add_module(f"box{i + 2}", DepthwiseBAN(c, c, cls_out_channels))
        if weighted:
            self.cls_weight = nn.Parameter(torch.ones(len(in_channels)))
            self.loc_weight = nn.Parameter(torch.ones(len(in_channels)))
        self.loc_scale = nn.Parameter(torch.ones(len(in_channels)))

    def _level(self, i: int) -> DepthwiseBAN:
        return getattr(self, f"box{i + 2}")

    def kernels(self, zs: Sequence[torch.Tensor]) -> list:
        """Template features per level -> the correlation kernels (computed once per sequence)."""
        return [self._level(i).kernels(z) for i, z in enumerate(zs)]

    def forward_with_kernels(self, ks: list, xs: Sequence[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """Search features per level and the template kernels -> fused ``cls``, ``loc``."""
        cls, loc = [], []
        for i, x in enumerate(xs):
            c, raw = self._level(i).forward_with_kernels(ks[i], x)
            cls.append(c)
            loc.append(torch.exp(raw * self.loc_scale[i]))
        cw = self.cls_weight if self.weighted else None
        lw = self.loc_weight if self.weighted else None
        return fuse_levels(cls, cw), fuse_levels(loc, lw)

    def forward(
        self, zs: Sequence[torch.Tensor], xs: Sequence[torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_with_kernels(self.kernels(zs), xs)
