"""Restormer (Zamir et al., CVPR 2022), real-denoising configuration, official attribute names.

Defaults are the real-denoising model: dim 48, blocks [4, 6, 6, 8], 4 refinement blocks, heads
[1, 2, 4, 8], GDFN factor 2.66, no bias, BiasFree LayerNorm (26.1M parameters). A 4-level U-Net of
transformer blocks; Restormer's own down/up-sampling (conv to C/2 or 2C without bias, then pixel
(un)shuffle); output = input + residual. Any H x W (the stage pads to a multiple of 8).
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
from .blocks import TransformerBlock


@dataclass(frozen=True)
class RestormerOptions(StageOptions):
    """The options of the ``restormer`` stage: the network's size (defaults: real denoising)."""

    #: Channels at full resolution (2x, 4x, 8x that at the three lower levels).
    dim: int = 48
    #: Transformer blocks per level, full resolution first.
    num_blocks: tuple[int, int, int, int] = (4, 6, 6, 8)
    #: Transformer blocks of the refinement stage.
    num_refinement_blocks: int = 4
    #: Attention heads per level, full resolution first.
    heads: tuple[int, int, int, int] = (1, 2, 4, 8)
    #: GDFN hidden width factor (hidden = int(C x factor)).
    ffn_expansion_factor: float = 2.66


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
        dim: int = RestormerOptions.dim,
        num_blocks: tuple[int, int, int, int] = RestormerOptions.num_blocks,
        num_refinement_blocks: int = RestormerOptions.num_refinement_blocks,
        heads: tuple[int, int, int, int] = RestormerOptions.heads,
        ffn_expansion_factor: float = RestormerOptions.ffn_expansion_factor,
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
    """The ``restormer`` stage: ``weights`` a file (official ``{'params': ...}`` works) or ``"random"``;
    ``options``: those of :class:`RestormerOptions` (the size; smaller ones for tests)."""
    o = from_mapping(RestormerOptions, options, f"{entry.label} options", noun="option")
    size = {k: getattr(o, k) for k in ("dim", "num_blocks", "num_refinement_blocks", "heads")}
    net = Restormer(**size, ffn_expansion_factor=o.ffn_expansion_factor)
    load_weights(net, weights, entry)
    return NetStage(net, "restormer", multiple=8, check_inputs=o.check_inputs)
