"""DnCNN (Zhang et al., TIP 2017): 17 conv layers, 64 features, residual (predicts the noise).

The layout of the authors' PyTorch re-implementation: conv 3->64 with bias + ReLU, 15 x (conv 64->64
without bias, BatchNorm (eps 1e-4, momentum 0.95), ReLU), conv 64->3 without bias; output = input -
noise. Keys ``model.<i>.*`` (a plain Sequential); no official colour checkpoint is bundled or assumed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from ..config import from_mapping
from ..registry import Entry
from ..stage import NetStage, StageOptions
from ..weights import load_weights


@dataclass(frozen=True)
class DnCNNOptions(StageOptions):
    """The options of the ``dncnn`` stage (the network's size; the defaults are the paper's)."""

    #: Channels of every hidden conv layer.
    features: int = 64
    #: Conv layers in all (first and last included); at least 2.
    depth: int = 17


class DnCNN(nn.Module):
    """N x 3 x H x W (any size) -> the same; ``depth`` conv layers of ``features`` channels."""

    def __init__(
        self, channels: int = 3, features: int = DnCNNOptions.features, depth: int = DnCNNOptions.depth
    ):
        super().__init__()
        layers: list[nn.Module] = [
            nn.Conv2d(channels, features, 3, padding=1, bias=True),
            nn.ReLU(inplace=True),
        ]
        for _ in range(depth - 2):
            layers += [
                nn.Conv2d(features, features, 3, padding=1, bias=False),
                nn.BatchNorm2d(features, momentum=0.95, eps=1e-4),
                nn.ReLU(inplace=True),
            ]
        layers.append(nn.Conv2d(features, channels, 3, padding=1, bias=False))
        self.model = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x - self.model(x)


def build_dncnn(entry: Entry, weights: str | os.PathLike | None = None, **options: Any) -> NetStage:
    """The ``dncnn`` stage: ``weights`` a file (KAIR-style keys ``model.*``) or ``"random"``;
    ``options``: those of :class:`DnCNNOptions`."""
    o = from_mapping(DnCNNOptions, options, f"{entry.label} options", noun="option")
    net = DnCNN(features=o.features, depth=o.depth)
    load_weights(net, weights, entry)
    return NetStage(net, "dncnn", check_inputs=o.check_inputs)
