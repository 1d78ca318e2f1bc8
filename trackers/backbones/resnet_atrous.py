"""pysot's atrous ResNet-50 (``resnet_atrous``): stride 8 for layers 2-4, 3x3 projection shortcuts.

Input N x 3 x S x S float BGR 0-255. Outputs (per ``used_layers``, indices into
[stem, layer1, layer2, layer3, layer4]): 64 / 256 / 512 / 1024 / 2048 channels; layers 2-4 are 15 x 15 at
S = 127, 31 at 255, 35 at 287 (trackers.md §2.2). Keys match ``backbone.`` of the official models.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

EXPANSION = 4
#: Blocks per layer of ResNet-50.
BLOCKS = (3, 4, 6, 3)


class Bottleneck(nn.Module):
    """1x1 -> 3x3 (stride, dilation) -> 1x1 x4, with pysot's padding rules."""

    def __init__(
        self,
        inplanes: int,
        planes: int,
        stride: int = 1,
        downsample: nn.Module | None = None,
        dilation: int = 1,
    ):
        super().__init__()
        padding = 2 - stride
        if downsample is not None and dilation > 1:
            dilation = dilation // 2  # the first block of a dilated layer uses half the dilation
        if dilation > 1:
            padding = dilation
        self.conv1 = nn.Conv2d(inplanes, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride, padding, dilation=dilation, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.conv3 = nn.Conv2d(planes, planes * EXPANSION, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(planes * EXPANSION)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        identity = x if self.downsample is None else self.downsample(x)
        return self.relu(out + identity)


class ResNet50Atrous(nn.Module):
    """ResNet-50 as modified by pysot (conv1 padding 0, dilated layer3/4, 3x3 shortcuts).

    Args:
        used_layers: which of [stem, layer1, layer2, layer3, layer4] to return (official [2, 3, 4]);
            layer3 / layer4 are not built when not used (SiamMask's case).
        width_mult: scales every width (1.0 = official; small values give the cheap networks the
            tests and CPU training use, with the same layers and key names).
    """

    def __init__(self, used_layers: Sequence[int] = (2, 3, 4), width_mult: float = 1.0):
        super().__init__()
        self.used_layers = list(used_layers)
        w = [max(1, int(c * width_mult)) for c in (64, 128, 256, 512)]
        self.inplanes = w[0]
        self.conv1 = nn.Conv2d(3, w[0], 7, 2, 0, bias=False)
        self.bn1 = nn.BatchNorm2d(w[0])
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        self.layer1 = self._make_layer(w[0], BLOCKS[0])
        self.layer2 = self._make_layer(w[1], BLOCKS[1], stride=2)
        self.layer3 = (
            self._make_layer(w[2], BLOCKS[2], dilation=2) if 3 in self.used_layers else nn.Identity()
        )
        self.layer4 = (
            self._make_layer(w[3], BLOCKS[3], dilation=4) if 4 in self.used_layers else nn.Identity()
        )
        widths = (w[0], w[0] * EXPANSION, w[1] * EXPANSION, w[2] * EXPANSION, w[3] * EXPANSION)
        self.out_channels = [widths[i] for i in self.used_layers]
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                n = m.kernel_size[0] * m.kernel_size[1] * m.out_channels
                m.weight.data.normal_(0, math.sqrt(2.0 / n))
            elif isinstance(m, nn.BatchNorm2d):
                m.weight.data.fill_(1)
                m.bias.data.zero_()

    def _make_layer(self, planes: int, blocks: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
        downsample = None
        out = planes * EXPANSION
        if stride != 1 or self.inplanes != out:
            if stride == 1 and dilation == 1:
                conv = nn.Conv2d(self.inplanes, out, 1, stride, bias=False)
            else:
                dd, pad = (dilation // 2, dilation // 2) if dilation > 1 else (1, 0)
                conv = nn.Conv2d(self.inplanes, out, 3, stride, pad, dilation=dd, bias=False)
            downsample = nn.Sequential(conv, nn.BatchNorm2d(out))
        layers = [Bottleneck(self.inplanes, planes, stride, downsample, dilation)]
        self.inplanes = out
        layers += [Bottleneck(out, planes, dilation=dilation) for _ in range(1, blocks)]
        return nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor] | torch.Tensor:
        stem = self.relu(self.bn1(self.conv1(x)))
        p1 = self.layer1(self.maxpool(stem))
        p2 = self.layer2(p1)
        p3 = self.layer3(p2)
        p4 = self.layer4(p3)
        outs = [stem, p1, p2, p3, p4]
        picked = [outs[i] for i in self.used_layers]
        return picked[0] if len(picked) == 1 else picked
