"""pysot's MobileNetV2 backbone (width 1.4, dilated last stages), children ``layer0`` ... ``layer7``.

Input N x 3 x S x S float BGR 0-255. ``used_layers`` [3, 5, 7] give 44 / 134 / 448 channels at
15 x 15 (S = 127), 31 x 31 (255) or 35 x 35 (287) (trackers.md §2.6).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

#: (expand t, channels c, blocks n, stride s, dilation d) of layer1..layer7.
SETTINGS = (
    (1, 16, 1, 1, 1),
    (6, 24, 2, 2, 1),
    (6, 32, 3, 2, 1),
    (6, 64, 4, 1, 2),
    (6, 96, 3, 1, 2),
    (6, 160, 3, 1, 4),
    (6, 320, 1, 1, 4),
)
STEM_CHANNELS = 32


class InvertedResidual(nn.Module):
    """pw expand -> dw 3x3 -> pw linear, keys ``conv.{0,1,3,4,6,7}``; residual when shapes allow."""

    def __init__(self, inp: int, oup: int, stride: int, expand: int, dilation: int = 1):
        super().__init__()
        hidden = inp * expand
        padding = dilation if dilation > 1 else 2 - stride
        self.use_res = stride == 1 and inp == oup
        self.conv = nn.Sequential(
            nn.Conv2d(inp, hidden, 1, bias=False),
            nn.BatchNorm2d(hidden),
            nn.ReLU6(inplace=True),
            nn.Conv2d(hidden, hidden, 3, stride, padding, dilation=dilation, groups=hidden, bias=False),
            nn.BatchNorm2d(hidden),
            nn.ReLU6(inplace=True),
            nn.Conv2d(hidden, oup, 1, bias=False),
            nn.BatchNorm2d(oup),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.conv(x)
        return x + out if self.use_res else out


class MobileNetV2(nn.Sequential):
    """The backbone as a Sequential of ``layer0``..``layer7``; forward returns the ``used_layers`` maps.

    Args:
        width_mult: channel multiplier (official 1.4; channels are truncated to integers).
        used_layers: indices of the returned stages (official [3, 5, 7]).
    """

    def __init__(self, width_mult: float = 1.4, used_layers: Sequence[int] = (3, 5, 7)):
        super().__init__()
        self.used_layers = list(used_layers)
        inp = int(STEM_CHANNELS * width_mult)
        self.add_module(
            "layer0",
            nn.Sequential(
                nn.Conv2d(3, inp, 3, 2, 0, bias=False), nn.BatchNorm2d(inp), nn.ReLU6(inplace=True)
            ),
        )
        self.channels = [inp]
        last_dilation = 1
        for k, (t, c, n, s, d) in enumerate(SETTINGS, start=1):
            oup = int(c * width_mult)
            blocks = []
            for i in range(n):
                if i == 0:
                    first_d = d if d == last_dilation else max(d // 2, 1)
                    blocks.append(InvertedResidual(inp, oup, s, t, first_d))
                else:
                    blocks.append(InvertedResidual(inp, oup, 1, t, d))
                inp = oup
            last_dilation = d
            self.add_module(f"layer{k}", nn.Sequential(*blocks))
            self.channels.append(oup)
        self.out_channels = [self.channels[i] for i in self.used_layers]

    def forward(self, x: torch.Tensor) -> list[torch.Tensor] | torch.Tensor:  # type: ignore[override]
        outs = []
        for layer in self.children():
            x = layer(x)
            outs.append(x)
        picked = [outs[i] for i in self.used_layers]
        return picked[0] if len(picked) == 1 else picked
