"""SCT ("Tracker Meets Night"): U-Net with a spatial-channel Transformer bottleneck, official keys.

Architecture (specs/enhancers.md §2.1): four conv blocks with learned 4x4 stride-2 down-sampling
(3 -> 32 -> 64 -> 128 -> 256 at 128 -> 8 pixels), one LeWin Transformer block over the 64 spatial tokens
(dim 256), one over the 256 channel tokens (dim 64, laid out 16 x 16), a 3x3 output projection, four
transposed-conv up-sampling blocks with skip concatenation, and a 3x3 conv to 6 tanh channels: r (0-2)
and n (3-5), applied 8 times as ``x <- x + n; x <- x + r (x^2 - x)`` on the full-resolution input.

The network always runs at 128 x 128 (112 x 112 plus an 8-pixel reflection pad). ``official=True``
reproduces the official input handling: every input, even 112 x 112, is resized (the size guard never
matches), and the network stays in train mode (batch statistics in BatchNorm, DropPath 0.1 active in the
channel layer), as in the official tracking scripts. The default resizes only when needed, runs in eval
mode and clamps the output.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .base import LearnedEnhancer

#: Official constants: internal size, reflection pad, window side, heads, curve iterations.
INNER = 112
PAD = 8
WINDOW = 4
HEADS = 4
ITERATIONS = 8
DROP_PATH = 0.1
MLP_RATIO = 4


class ConvBlock(nn.Module):
    """[conv3x3 (bias) -> LeakyReLU(0.01)] x 2 (keys ``block.0``, ``block.2``)."""

    def __init__(self, in_ch: int, out_ch: int):
        super().__init__()
        self.block = nn.Sequential(
            nn.Conv2d(in_ch, out_ch, 3, 1, 1),
            nn.LeakyReLU(0.01, inplace=True),
            nn.Conv2d(out_ch, out_ch, 3, 1, 1),
            nn.LeakyReLU(0.01, inplace=True),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.block(x)


class LinearProjection(nn.Module):
    """q from ``to_q`` (dim -> dim), k and v from ``to_kv`` (dim -> 2 dim), split per head."""

    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.to_q = nn.Linear(dim, dim)
        self.to_kv = nn.Linear(dim, 2 * dim)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        b, n, c = x.shape
        q = self.to_q(x).reshape(b, n, self.heads, c // self.heads).transpose(1, 2)
        kv = self.to_kv(x).reshape(b, n, 2, self.heads, c // self.heads).permute(2, 0, 3, 1, 4)
        return q, kv[0], kv[1]


def relative_position_index(window: int) -> torch.Tensor:
    """The (window^2, window^2) index into a ((2 window - 1)^2, heads) relative-position bias table."""
    coords = torch.stack(torch.meshgrid(torch.arange(window), torch.arange(window), indexing="ij")).flatten(1)
    rel = (coords[:, :, None] - coords[:, None, :]).permute(1, 2, 0) + (window - 1)
    return rel[..., 0] * (2 * window - 1) + rel[..., 1]


class WindowAttention(nn.Module):
    """Multi-head self-attention inside 4 x 4 windows with a learned relative-position bias."""

    def __init__(self, dim: int, window: int = WINDOW, heads: int = HEADS):
        super().__init__()
        self.window, self.heads = window, heads
        self.scale = (dim // heads) ** -0.5
        self.relative_position_bias_table = nn.Parameter(torch.zeros((2 * window - 1) ** 2, heads))
        nn.init.trunc_normal_(self.relative_position_bias_table, std=0.02)
        self.register_buffer("relative_position_index", relative_position_index(window), persistent=True)
        self.qkv = LinearProjection(dim, heads)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (windows x B) x window^2 x dim."""
        q, k, v = self.qkv(x)
        attn = (q * self.scale) @ k.transpose(-2, -1)
        n = self.window * self.window
        bias = self.relative_position_bias_table[self.relative_position_index.reshape(-1)]
        attn = attn + bias.reshape(n, n, -1).permute(2, 0, 1).unsqueeze(0)
        out = attn.softmax(-1) @ v
        return self.proj(out.transpose(1, 2).reshape(x.shape))


class ConvBNAct(nn.Module):
    """``conv`` = Sequential(conv without bias, BatchNorm[, GELU])."""

    def __init__(self, ch: int, kernel: int, groups: int, act: bool):
        super().__init__()
        layers: list[nn.Module] = [
            nn.Conv2d(ch, ch, kernel, 1, kernel // 2, groups=groups, bias=False),
            nn.BatchNorm2d(ch),
        ]
        if act:
            layers.append(nn.GELU())
        self.conv = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class ResBlockMLP(nn.Module):
    """Linear + GELU, a residual conv branch on the square token map, Linear (keys linear1/block/linear2)."""

    def __init__(self, dim: int, ratio: int = MLP_RATIO):
        super().__init__()
        hidden = dim * ratio
        self.linear1 = nn.Sequential(nn.Linear(dim, hidden), nn.GELU())
        self.block = nn.Sequential(ConvBNAct(hidden, 1, 1, act=True), ConvBNAct(hidden, 3, hidden, act=False))
        self.act = nn.GELU()
        self.linear2 = nn.Sequential(nn.Linear(hidden, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        side = int(round(n**0.5))
        y = self.linear1(x)
        m = y.transpose(1, 2).reshape(b, -1, side, side)
        m = m + self.act(self.block(m))
        return self.linear2(m.flatten(2).transpose(1, 2))


def drop_path(x: torch.Tensor, p: float, training: bool) -> torch.Tensor:
    """Stochastic depth per sample (identity when not training or ``p == 0``)."""
    if p == 0.0 or not training:
        return x
    keep = 1.0 - p
    mask = x.new_empty((x.shape[0],) + (1,) * (x.ndim - 1)).bernoulli_(keep)
    return x * mask / keep


class LeWinBlock(nn.Module):
    """x + Attn(LN(x)) then x + MLP(LN(x)), windowed attention over a square token grid, no shift."""

    def __init__(self, dim: int, drop: float):
        super().__init__()
        self.drop = drop
        self.norm1 = nn.LayerNorm(dim)
        self.attn = WindowAttention(dim)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = ResBlockMLP(dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, c = x.shape
        side, w = int(round(n**0.5)), WINDOW
        y = (
            self.norm1(x)
            .reshape(b, side // w, w, side // w, w, c)
            .permute(0, 1, 3, 2, 4, 5)
            .reshape(-1, w * w, c)
        )
        y = self.attn(y).reshape(b, side // w, side // w, w, w, c).permute(0, 1, 3, 2, 4, 5).reshape(b, n, c)
        x = x + drop_path(y, self.drop, self.training)
        return x + drop_path(self.mlp(self.norm2(x)), self.drop, self.training)


class EncoderLayer(nn.Module):
    """A layer of one LeWin block (key ``blocks.0``)."""

    def __init__(self, dim: int, drop: float):
        super().__init__()
        self.blocks = nn.ModuleList([LeWinBlock(dim, drop)])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for block in self.blocks:
            x = block(x)
        return x


class OutputProj(nn.Module):
    """3x3 conv 256 -> 256, no activation (key ``proj.0``)."""

    def __init__(self, ch: int):
        super().__init__()
        self.proj = nn.Sequential(nn.Conv2d(ch, ch, 3, 1, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x)


class SCTNet(nn.Module):
    """The official SCT network (7,913,774 parameters, 108 state_dict keys).

    ``forward(x)`` takes N x 3 x 128 x 128 RGB in [0, 1] (the padded internal size) and returns the
    6-channel tanh map (r, n) at 128 x 128; :meth:`enhance` does the official resize/pad/curve.
    """

    def __init__(self, embed_dim: int = 32):
        super().__init__()
        e = embed_dim
        self.ConvBlock1, self.pool1 = ConvBlock(3, e), nn.Conv2d(e, e, 4, 2, 1)
        self.ConvBlock2, self.pool2 = ConvBlock(e, 2 * e), nn.Conv2d(2 * e, 2 * e, 4, 2, 1)
        self.ConvBlock3, self.pool3 = ConvBlock(2 * e, 4 * e), nn.Conv2d(4 * e, 4 * e, 4, 2, 1)
        self.ConvBlock4, self.pool4 = ConvBlock(4 * e, 8 * e), nn.Conv2d(8 * e, 8 * e, 4, 2, 1)
        tokens = ((INNER + 2 * PAD) // 16) ** 2  # 64 spatial tokens at the bottleneck
        drops = torch.linspace(0, DROP_PATH, 2).tolist()
        self.encoderlayer_0 = EncoderLayer(8 * e, drops[0])
        self.encoderlayer_1 = EncoderLayer(tokens, drops[1])
        self.output_proj = OutputProj(8 * e)
        self.upv6, self.ConvBlock6 = nn.ConvTranspose2d(8 * e, 8 * e, 2, 2), ConvBlock(16 * e, 8 * e)
        self.upv7, self.ConvBlock7 = nn.ConvTranspose2d(8 * e, 4 * e, 2, 2), ConvBlock(8 * e, 4 * e)
        self.upv8, self.ConvBlock8 = nn.ConvTranspose2d(4 * e, 2 * e, 2, 2), ConvBlock(4 * e, 2 * e)
        self.upv9, self.ConvBlock9 = nn.ConvTranspose2d(2 * e, e, 2, 2), ConvBlock(2 * e, e)
        self.conv10 = nn.Sequential(nn.Conv2d(e, 6, 3, 1, 1), nn.Tanh())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c1 = self.ConvBlock1(x)
        c2 = self.ConvBlock2(self.pool1(c1))
        c3 = self.ConvBlock3(self.pool2(c2))
        c4 = self.ConvBlock4(self.pool3(c3))
        p4 = self.pool4(c4)
        b, c, h, w = p4.shape
        t = self.encoderlayer_0(p4.flatten(2).transpose(1, 2))  # B x hw x C: spatial tokens
        t = self.encoderlayer_1(t.transpose(1, 2))  # B x C x hw: channel tokens
        m = self.output_proj(t.reshape(b, c, h, w))
        u = self.ConvBlock6(torch.cat([self.upv6(m), c4], 1))
        u = self.ConvBlock7(torch.cat([self.upv7(u), c3], 1))
        u = self.ConvBlock8(torch.cat([self.upv8(u), c2], 1))
        u = self.ConvBlock9(torch.cat([self.upv9(u), c1], 1))
        return self.conv10(u)

    def enhance(self, x: torch.Tensor, always_resize: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
        """Resize to 112, reflect-pad to 128, run, crop, resize back, apply the curve: ``(enhanced, maps)``.

        ``always_resize=True`` is the official behaviour (its size guard never matches); ``False``
        skips the two resizes when the input already is 112 x 112.
        """
        h, w = x.shape[-2:]
        resize = always_resize or (h, w) != (INNER, INNER)
        small = F.interpolate(x, size=(INNER, INNER), mode="bilinear", align_corners=False) if resize else x
        maps = self.forward(F.pad(small, (PAD, PAD, PAD, PAD), mode="reflect"))[..., PAD:-PAD, PAD:-PAD]
        if resize:
            maps = F.interpolate(maps, size=(h, w), mode="bilinear", align_corners=False)
        r, n = maps[:, :3], maps[:, 3:]
        for _ in range(ITERATIONS):
            x = x + n
            x = x + r * (torch.pow(x, 2) - x)
        return x, maps


@dataclass(frozen=True)
class SCTOptions:
    """Options of the ``sct`` stage.

    Attributes:
        official: official input handling (always resize) and train-mode inference (BatchNorm batch
            statistics, DropPath 0.1), as in the official tracking scripts.
        clamp: clamp the output to [0, 1] (the official code does not; n added 8 times can leave it).
    """

    official: bool = False
    clamp: bool = True


class SCTEnhancer(LearnedEnhancer):
    """The ``sct`` stage: RGB [0, 1] N x 3 x H x W in and out, any H and W (the net runs at 128 x 128)."""

    name = "sct"

    def __init__(self, options: SCTOptions | None = None, check_inputs: bool = True):
        options = options or SCTOptions()
        super().__init__(SCTNet(), clamp=options.clamp, check_inputs=check_inputs)
        self.options = options

    def train(self, mode: bool = True) -> SCTEnhancer:
        """In official mode the network stays in train mode whatever the stage's mode (official quirk)."""
        super().train(mode)
        if self.options.official:
            self.net.train(True)
        return self

    def process(self, x: torch.Tensor) -> torch.Tensor:
        if self.options.official:
            self.net.train(True)
        out, _ = self.net.enhance(self.to_net(x), always_resize=self.options.official)
        return self.finish(out).to(x.dtype)
