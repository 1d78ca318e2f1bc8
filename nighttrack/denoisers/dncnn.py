"""DnCNN (Zhang et al., TIP 2017): 17 conv layers, 64 features, residual (predicts the noise).

The layout of the authors' PyTorch re-implementation: conv 3->64 with bias + ReLU, 15 x (conv 64->64
without bias, BatchNorm (eps 1e-4, momentum 0.95), ReLU), conv 64->3 without bias; output = input -
noise. Keys ``model.<i>.*`` (a plain Sequential); no official colour checkpoint is bundled or assumed.
"""

from __future__ import annotations

import os
from typing import Any

import torch
from torch import nn

from ..registry import Entry
from ..stage import Stage
from ..weights import load_weights


class DnCNN(nn.Module):
    """N x 3 x H x W (any size) -> the same; ``depth`` conv layers of ``features`` channels."""

    def __init__(self, channels: int = 3, features: int = 64, depth: int = 17):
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


class NetStage(Stage):
    """A fully convolutional denoiser network as a stage (any size; output clamped to [0, 1])."""

    def __init__(self, net: nn.Module, name: str, multiple: int = 1, check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        self.net = net.eval()
        self.name = name
        self.multiple = multiple

    def process(self, x: torch.Tensor) -> torch.Tensor:
        from .stage import pad_reflect

        h, w = x.shape[2:]
        m = self.multiple
        y = self.net(pad_reflect(x.float(), -(-h // m) * m, -(-w // m) * m))
        return y[:, :, :h, :w].clamp(0, 1).to(x.dtype)


def build_dncnn(entry: Entry, weights: str | os.PathLike | None = None, **options: Any) -> NetStage:
    """The ``dncnn`` stage: ``weights`` a file (KAIR-style keys ``model.*``) or ``"random"``."""
    net = DnCNN(**{k: options.pop(k) for k in ("features", "depth") if k in options})
    load_weights(net, weights, entry)
    return NetStage(net, "dncnn", **options)
