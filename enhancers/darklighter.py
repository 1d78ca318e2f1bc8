"""DarkLighter ("ME-Net"): the official network (keys ``e_conv1..5,7,8``) and its stage.

Seven plain 3x3 convolutions of 32 features with ReLU (specs/enhancers.md §3.1); two tanh heads give
8 single-channel gain maps r and 8 offset maps n, one per iteration, broadcast over RGB:
``x <- (x - n_i) * (1 + r_i)`` for i = 1..8. The forward returns ``(enhanced, 1 + r, n)``, unclamped.
It runs at full resolution on any H x W.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .base import LearnedEnhancer

NUMBER_F = 32
ITERATIONS = 8


def _conv(in_ch: int, out_ch: int) -> nn.Conv2d:
    return nn.Conv2d(in_ch, out_ch, kernel_size=3, stride=1, padding=1, bias=True)


class DarkLighterNet(nn.Module):
    """The official DarkLighter network (74,768 parameters; official state_dict keys)."""

    def __init__(self):
        super().__init__()
        f = NUMBER_F
        self.relu = nn.ReLU(inplace=True)
        self.e_conv1 = _conv(3, f)
        self.e_conv2 = _conv(f, f)
        self.e_conv3 = _conv(2 * f, f)
        self.e_conv4 = _conv(2 * f, f)
        self.e_conv5 = _conv(2 * f, f)
        self.e_conv7 = _conv(2 * f, ITERATIONS)
        self.e_conv8 = _conv(2 * f, ITERATIONS)

    def init_official(self, generator: torch.Generator | None = None) -> None:
        """The official training init: conv weights from N(0, 0.02) (biases keep PyTorch's default)."""
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                with torch.no_grad():
                    m.weight.normal_(0.0, 0.02, generator=generator)

    def maps(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Gain maps 1 + r and offset maps n, each N x 8 x H x W, for an RGB [0, 1] input."""
        x1 = self.relu(self.e_conv1(x))
        x2 = self.relu(self.e_conv2(x1))
        x3 = self.relu(self.e_conv3(torch.cat([x1, x2], 1)))
        x4 = self.relu(self.e_conv4(torch.cat([x2, x3], 1)))
        x5 = self.relu(self.e_conv5(torch.cat([x3, x4], 1)))
        cat = torch.cat([x4, x5], 1)
        r = torch.tanh(self.e_conv7(cat))
        n = torch.tanh(self.e_conv8(cat))
        return 1.0 + r, n

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Official forward: ``(enhanced, 1 + r, n)``."""
        gain, offset = self.maps(x)
        for i in range(ITERATIONS):
            x = (x - offset[:, i : i + 1]) * gain[:, i : i + 1]
        return x, gain, offset


@dataclass(frozen=True)
class DarkLighterOptions:
    """Options of the ``darklighter`` stage.

    Attributes:
        clamp: clamp the output to [0, 1] (the official network does not; the official trackers do not
            either, which lets values outside [0, 255] reach the tracker).
    """

    clamp: bool = True


class DarkLighterEnhancer(LearnedEnhancer):
    """The ``darklighter`` stage: the network at full resolution, then clamp. RGB [0, 1] in and out."""

    name = "darklighter"

    def __init__(self, options: DarkLighterOptions | None = None, check_inputs: bool = True):
        options = options or DarkLighterOptions()
        super().__init__(DarkLighterNet(), clamp=options.clamp, check_inputs=check_inputs)
        self.options = options

    def process(self, x: torch.Tensor) -> torch.Tensor:
        out, _, _ = self.net(self.to_net(x))
        return self.finish(out).to(x.dtype)
