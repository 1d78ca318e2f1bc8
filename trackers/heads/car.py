"""SiamCAR's CAR head (trackers.md §2.8): classification, centerness and exp-positive ltrb regression.

Input B x 256 x S x S (the fused correlation map); outputs ``cls`` B x 2 x S x S logits,
``loc`` B x 4 x S x S distances (l, t, r, b) in search-patch pixels, ``cen`` B x 1 x S x S logits.
"""

from __future__ import annotations

import math

import torch
from torch import nn

#: Prior probability behind the ``cls_logits`` bias initialisation (focal-loss style).
PRIOR_PROB = 0.01
NUM_CONVS = 4
GROUPS = 32


def _tower(channels: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for _ in range(NUM_CONVS):
        layers += [
            nn.Conv2d(channels, channels, 3, padding=1),
            nn.GroupNorm(GROUPS, channels),
            nn.ReLU(),
        ]
    return nn.Sequential(*layers)


class CARHead(nn.Module):
    """Towers of 4 x (conv3x3 + GroupNorm(32) + ReLU); keys ``cls_tower``, ``bbox_tower``, ``cls_logits``,
    ``bbox_pred``, ``centerness`` as in the official checkpoint."""

    def __init__(self, in_channels: int = 256, num_classes: int = 2):
        super().__init__()
        self.cls_tower = _tower(in_channels)
        self.bbox_tower = _tower(in_channels)
        self.cls_logits = nn.Conv2d(in_channels, num_classes, 3, padding=1)
        self.bbox_pred = nn.Conv2d(in_channels, 4, 3, padding=1)
        self.centerness = nn.Conv2d(in_channels, 1, 3, padding=1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.normal_(m.weight, std=0.01)
                nn.init.constant_(m.bias, 0)
        nn.init.constant_(self.cls_logits.bias, -math.log((1 - PRIOR_PROB) / PRIOR_PROB))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        c = self.cls_tower(x)
        return self.cls_logits(c), torch.exp(self.bbox_pred(self.bbox_tower(x))), self.centerness(c)
