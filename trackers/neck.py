"""pysot's neck (``AdjustLayer`` / ``AdjustAllLayer``): 1x1 conv + BN per level to 256 channels.

Template maps narrower than 20 are centre-cropped to ``center_size`` (7): from (W - 7) // 2 in pysot
(index 4 for W = 15; SiamCAR hard-codes 4:11, the same window for W = 15). Search maps pass unchanged.
Keys: ``downsample.{0,1}.*`` (one level) or ``downsample{2,3,4}.downsample.{0,1}.*`` (several).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

#: Maps at least this wide are search maps and are not cropped.
CROP_BELOW = 20


class AdjustLayer(nn.Module):
    """One level: Conv1x1(in -> out, no bias) + BN, then the template centre crop."""

    def __init__(self, in_channels: int, out_channels: int, center_size: int = 7):
        super().__init__()
        self.center_size = center_size
        self.downsample = nn.Sequential(
            nn.Conv2d(in_channels, out_channels, kernel_size=1, bias=False), nn.BatchNorm2d(out_channels)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.downsample(x)
        if x.shape[3] < CROP_BELOW:
            lo = (x.shape[3] - self.center_size) // 2
            x = x[:, :, lo : lo + self.center_size, lo : lo + self.center_size]
        return x


class AdjustAllLayer(nn.Module):
    """Several levels; attributes ``downsample2``, ``downsample3``, ... (or ``downsample`` for one)."""

    def __init__(self, in_channels: Sequence[int], out_channels: Sequence[int], center_size: int = 7):
        super().__init__()
        self.num = len(out_channels)
        if self.num == 1:
            self.downsample = AdjustLayer(in_channels[0], out_channels[0], center_size)
        else:
            for i, (cin, cout) in enumerate(zip(in_channels, out_channels)):
                self.add_module(f"downsample{i + 2}", AdjustLayer(cin, cout, center_size))

    def forward(self, features: torch.Tensor | Sequence[torch.Tensor]) -> torch.Tensor | list[torch.Tensor]:
        if self.num == 1:
            return self.downsample(features)  # type: ignore[arg-type]
        return [getattr(self, f"downsample{i + 2}")(f) for i, f in enumerate(features)]  # type: ignore[arg-type]
