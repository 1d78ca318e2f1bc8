"""Restormer (Zamir et al., CVPR 2022), real-denoising configuration, official attribute names.

Defaults are the real-denoising model: dim 48, blocks [4, 6, 6, 8], 4 refinement blocks, heads
[1, 2, 4, 8], GDFN factor 2.66, no bias, BiasFree LayerNorm (26.1M parameters). A 4-level U-Net of
transformer blocks; Restormer's own down/up-sampling (conv to C/2 or 2C without bias, then pixel
(un)shuffle); output = input + residual. Any H x W (the stage pads to a multiple of 8).
"""

from __future__ import annotations

import os
from typing import Any

import torch
from torch import nn

from ..registry import Entry
from ..stage import NetStage
from ..weights import load_weights
from .blocks import TransformerBlock


def _level(dim: int, n: int, heads: int, ffn: float, bias: bool, norm: str) -> nn.Sequential:
    return nn.Sequential(*[TransformerBlock(dim, heads, ffn, bias, norm) for _ in range(n)])


class _Down(nn.Module):
    def __init__(self, c: int):
        super().__init__()
        self.body = nn.Sequential(nn.Conv2d(c, c // 2, 3, padding=1, bias=False), nn.PixelUnshuffle(2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class _Up(nn.Module):
    def __init__(self, c: int):
        super().__init__()
        self.body = nn.Sequential(nn.Conv2d(c, c * 2, 3, padding=1, bias=False), nn.PixelShuffle(2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class _PatchEmbed(nn.Module):
    def __init__(self, cin: int, dim: int, bias: bool):
        super().__init__()
        self.proj = nn.Conv2d(cin, dim, 3, padding=1, bias=bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x)


class Restormer(nn.Module):
    """The Restormer network; N x 3 x H x W (H, W multiples of 8) -> the same."""

    def __init__(
        self,
        dim: int = 48,
        num_blocks: tuple[int, int, int, int] = (4, 6, 6, 8),
        num_refinement_blocks: int = 4,
        heads: tuple[int, int, int, int] = (1, 2, 4, 8),
        ffn_expansion_factor: float = 2.66,
        bias: bool = False,
        layer_norm: str = "BiasFree",
    ):
        super().__init__()
        f, b, n = ffn_expansion_factor, bias, layer_norm
        self.patch_embed = _PatchEmbed(3, dim, bias)
        self.encoder_level1 = _level(dim, num_blocks[0], heads[0], f, b, n)
        self.down1_2 = _Down(dim)
        self.encoder_level2 = _level(dim * 2, num_blocks[1], heads[1], f, b, n)
        self.down2_3 = _Down(dim * 2)
        self.encoder_level3 = _level(dim * 4, num_blocks[2], heads[2], f, b, n)
        self.down3_4 = _Down(dim * 4)
        self.latent = _level(dim * 8, num_blocks[3], heads[3], f, b, n)
        self.up4_3 = _Up(dim * 8)
        self.reduce_chan_level3 = nn.Conv2d(dim * 8, dim * 4, 1, bias=bias)
        self.decoder_level3 = _level(dim * 4, num_blocks[2], heads[2], f, b, n)
        self.up3_2 = _Up(dim * 4)
        self.reduce_chan_level2 = nn.Conv2d(dim * 4, dim * 2, 1, bias=bias)
        self.decoder_level2 = _level(dim * 2, num_blocks[1], heads[1], f, b, n)
        self.up2_1 = _Up(dim * 2)
        self.decoder_level1 = _level(dim * 2, num_blocks[0], heads[0], f, b, n)
        self.refinement = _level(dim * 2, num_refinement_blocks, heads[0], f, b, n)
        self.output = nn.Conv2d(dim * 2, 3, 3, padding=1, bias=bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e1 = self.encoder_level1(self.patch_embed(x))
        e2 = self.encoder_level2(self.down1_2(e1))
        e3 = self.encoder_level3(self.down2_3(e2))
        lat = self.latent(self.down3_4(e3))
        d3 = self.decoder_level3(self.reduce_chan_level3(torch.cat([self.up4_3(lat), e3], 1)))
        d2 = self.decoder_level2(self.reduce_chan_level2(torch.cat([self.up3_2(d3), e2], 1)))
        d1 = self.decoder_level1(torch.cat([self.up2_1(d2), e1], 1))
        return self.output(self.refinement(d1)) + x


def build_restormer(entry: Entry, weights: str | os.PathLike | None = None, **options: Any) -> NetStage:
    """The ``restormer`` stage: ``weights`` a file (official ``{'params': ...}`` works) or ``"random"``.

    Options ``dim``, ``num_blocks``, ``num_refinement_blocks``, ``heads`` change the size (tests).
    """
    keys = ("dim", "num_blocks", "num_refinement_blocks", "heads", "ffn_expansion_factor")
    net = Restormer(**{k: options.pop(k) for k in keys if k in options})
    load_weights(net, weights, entry)
    return NetStage(net, "restormer", multiple=8, **options)
