"""pysot's depthwise RPN heads (trackers.md §2.4).

Outputs for one pair: ``cls`` B x 2A x S x S (channels 0..A-1 background, A..2A-1 foreground) and
``loc`` B x 4A x S x S (dx for every anchor, then dy, dw, dh); flattening runs (anchor, row, col).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ..xcorr import xcorr_depthwise


def _adapter(cin: int, hidden: int, kernel: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, hidden, kernel_size=kernel, bias=False), nn.BatchNorm2d(hidden), nn.ReLU(inplace=True)
    )


class DepthwiseXCorr(nn.Module):
    """conv_kernel / conv_search adapters (3x3, no padding), depthwise xcorr, 1x1-1x1 head (last biased)."""

    def __init__(self, in_channels: int, hidden: int, out_channels: int, kernel_size: int = 3):
        super().__init__()
        self.conv_kernel = _adapter(in_channels, hidden, kernel_size)
        self.conv_search = _adapter(in_channels, hidden, kernel_size)
        self.head = nn.Sequential(
            nn.Conv2d(hidden, hidden, kernel_size=1, bias=False),
            nn.BatchNorm2d(hidden),
            nn.ReLU(inplace=True),
            nn.Conv2d(hidden, out_channels, kernel_size=1),
        )

    def kernel(self, z: torch.Tensor) -> torch.Tensor:
        """The template side (computed once per sequence)."""
        return self.conv_kernel(z)

    def forward_with_kernel(self, k: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """Search side given the precomputed template kernel ``k``."""
        return self.head(xcorr_depthwise(self.conv_search(x), k))

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        return self.forward_with_kernel(self.kernel(z), x)


class DepthwiseRPN(nn.Module):
    """One level: ``cls`` (2A channels) and ``loc`` (4A channels) DepthwiseXCorr branches."""

    def __init__(self, anchor_num: int = 5, in_channels: int = 256, hidden: int = 256):
        super().__init__()
        self.cls = DepthwiseXCorr(in_channels, hidden, 2 * anchor_num)
        self.loc = DepthwiseXCorr(in_channels, hidden, 4 * anchor_num)

    def kernels(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.cls.kernel(z), self.loc.kernel(z)

    def forward_with_kernels(self, ks, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.cls.forward_with_kernel(ks[0], x), self.loc.forward_with_kernel(ks[1], x)

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_with_kernels(self.kernels(z), x)


class MultiRPN(nn.Module):
    """Levels ``rpn2``, ``rpn3``, ... fused by a softmax of ``cls_weight``/``loc_weight`` or a mean."""

    def __init__(self, anchor_num: int, in_channels: Sequence[int], weighted: bool = False):
        super().__init__()
        self.weighted = weighted
        self.levels = len(in_channels)
        for i, c in enumerate(in_channels):
            self.add_module(f"rpn{i + 2}", DepthwiseRPN(anchor_num, c, c))
        if weighted:
            self.cls_weight = nn.Parameter(torch.ones(len(in_channels)))
            self.loc_weight = nn.Parameter(torch.ones(len(in_channels)))

    def _level(self, i: int) -> DepthwiseRPN:
        return getattr(self, f"rpn{i + 2}")

    def kernels(self, zs: Sequence[torch.Tensor]) -> list:
        return [self._level(i).kernels(z) for i, z in enumerate(zs)]

    def _fuse(self, outs: list[torch.Tensor], weight: torch.Tensor | None) -> torch.Tensor:
        if weight is None:
            return sum(outs) / len(outs)
        w = F.softmax(weight, 0)
        return sum(w[i] * o for i, o in enumerate(outs))

    def forward_with_kernels(self, ks: list, xs: Sequence[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        cls, loc = [], []
        for i, x in enumerate(xs):
            c, lo = self._level(i).forward_with_kernels(ks[i], x)
            cls.append(c)
            loc.append(lo)
        cw = self.cls_weight if self.weighted else None
        lw = self.loc_weight if self.weighted else None
        return self._fuse(cls, cw), self._fuse(loc, lw)

    def forward(
        self, zs: Sequence[torch.Tensor], xs: Sequence[torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_with_kernels(self.kernels(zs), xs)
