"""pysot's ``alexnetlegacy`` backbone: one ``features`` Sequential (keys ``features.{0..15}``).

Input 1 x 3 x S x S float, BGR 0-255 (no normalisation); output 256 channels (x ``width_mult``),
spatial 6 for S = 127, 22 for 255, 26 for 287 (trackers.md §2.5).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

#: Channel widths of the five conv layers before ``width_mult`` (input channels first).
WIDTHS = (3, 96, 256, 384, 384, 256)


class AlexNetLegacy(nn.Module):
    """AlexNet with BN, max-pool before ReLU, biased convs, no ReLU after the last BN.

    Args:
        width_mult: scales every width except the input (1.0 = official; 0.25-0.5 for CPU training).
    """

    def __init__(self, width_mult: float = 1.0):
        super().__init__()
        c: Sequence[int] = [3] + [int(w * width_mult) for w in WIDTHS[1:]]
        self.out_channels = c[5]
        self.features = nn.Sequential(
            nn.Conv2d(c[0], c[1], kernel_size=11, stride=2),
            nn.BatchNorm2d(c[1]),
            nn.MaxPool2d(kernel_size=3, stride=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(c[1], c[2], kernel_size=5),
            nn.BatchNorm2d(c[2]),
            nn.MaxPool2d(kernel_size=3, stride=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(c[2], c[3], kernel_size=3),
            nn.BatchNorm2d(c[3]),
            nn.ReLU(inplace=True),
            nn.Conv2d(c[3], c[4], kernel_size=3),
            nn.BatchNorm2d(c[4]),
            nn.ReLU(inplace=True),
            nn.Conv2d(c[4], c[5], kernel_size=3),
            nn.BatchNorm2d(c[5]),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features(x)
