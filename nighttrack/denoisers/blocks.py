"""The Restormer transformer block (MDTA channel attention + GDFN gated feed-forward), as CGDenoiser uses it.

Attribute names follow the official code so that checkpoints load strictly: ``norm1.body``, ``attn``
(``temperature``, ``qkv``, ``qkv_dwconv``, ``project_out``), ``norm2.body``, ``ffn`` (``project_in``,
``dwconv``, ``project_out``). Tensors are N x C x H x W; every op here accepts any H and W.

The forward is written for speed and keeps the official numerics (fp32 differences ~1e-6):

* the channel LayerNorm runs as ``F.layer_norm`` on an NHWC view (no copy for channels-last inputs);
* the channel ("transposed") attention computes in fp32 only the heads' diagonal blocks of q^T k (one
  batched GEMM over the pixels, 1/heads of the full product) and the L2 norms as one reduction, then
  one GEMM applies ``project_out`` folded into the block-diagonal attention map;
* the GDFN halves run as separate (sliced-weight) convolutions, so the gate is contiguous, and the
  gate runs on NHWC views (:func:`gelu_gate`);
* the 1x1 convolutions are plain convolutions, which the channels-last CPU kernels run as GEMMs.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

#: Epsilon of the official LayerNorm variance (biased variance, added inside the square root).
LN_EPS = 1e-5
#: Epsilon of the L2 normalisation of queries and keys (torch ``F.normalize`` default).
QK_EPS = 1e-12


class WithBiasLayerNorm(nn.Module):
    """LayerNorm over the channel axis of each pixel, with a learned weight and bias (C each)."""

    def __init__(self, channels: int):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(channels))
        self.bias = nn.Parameter(torch.zeros(channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.layer_norm(x.permute(0, 2, 3, 1), (x.shape[1],), self.weight, self.bias, LN_EPS)
        return y.permute(0, 3, 1, 2)


class BiasFreeLayerNorm(nn.Module):
    """Channel LayerNorm without mean subtraction and without bias (Restormer's real-denoising variant)."""

    def __init__(self, channels: int):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        var = x.var(dim=1, keepdim=True, unbiased=False)
        return x * torch.rsqrt(var + LN_EPS) * self.weight.view(1, -1, 1, 1)


class LayerNorm(nn.Module):
    """Wrapper holding the norm as ``body`` (official key layout ``normX.body.weight``)."""

    def __init__(self, channels: int, kind: str = "WithBias"):
        super().__init__()
        if kind == "WithBias":
            self.body: nn.Module = WithBiasLayerNorm(channels)
        elif kind == "BiasFree":
            self.body = BiasFreeLayerNorm(channels)
        else:
            raise ValueError(f"LayerNorm kind: expected 'WithBias' or 'BiasFree', got {kind!r}")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class Attention(nn.Module):
    """MDTA: multi-Dconv-head transposed attention (attention across channels, C/heads x C/heads maps)."""

    def __init__(self, dim: int, num_heads: int, bias: bool = False):
        super().__init__()
        if dim % num_heads:
            raise ValueError(f"attention: {dim} channels do not split into {num_heads} heads")
        self.num_heads = num_heads
        self.temperature = nn.Parameter(torch.ones(num_heads, 1, 1))
        self.qkv = nn.Conv2d(dim, dim * 3, kernel_size=1, bias=bias)
        self.qkv_dwconv = nn.Conv2d(dim * 3, dim * 3, kernel_size=3, padding=1, groups=dim * 3, bias=bias)
        self.project_out = nn.Conv2d(dim, dim, kernel_size=1, bias=bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c, h, w = x.shape
        heads, ch = self.num_heads, c // self.num_heads
        qkv = self.qkv_dwconv(self.qkv(x))
        # Pixels x channels view (no copy for channels-last tensors).
        t = qkv.permute(0, 2, 3, 1).reshape(n, h * w, 3 * c)
        with torch.autocast(device_type=x.device.type, enabled=False):
            # softmax(T * q.k / (|q| |k|)) per head is exactly the attention of L2-normalised q and k
            # (F.normalize clamps the norm at QK_EPS). Only the heads' diagonal blocks of q^T k are
            # computed: one batched GEMM over the pixels, (N, heads, C/heads, C/heads).
            qk = t[:, :, : 2 * c].float()
            blocks = qk.unflatten(2, (2 * heads, ch))  # (N, HW, 2 heads, ch): the q heads, then the k heads
            rows, cols = (
                blocks.permute(0, 2, 3, 1),
                blocks.transpose(1, 2),
            )  # (N, 2h, ch, HW), (N, 2h, HW, ch)
            gram = torch.matmul(rows[:, :heads], cols[:, heads:])  # (N, heads, ch, ch)
            # Squared norms: the diagonals of the blocks' self-Gram matrices (a GEMM beats a strided sum).
            sq = torch.diagonal(torch.matmul(rows, cols), dim1=2, dim2=3).reshape(n, 2 * c)
            norm = sq.clamp_min(0).sqrt().clamp_min(QK_EPS)  # (N, 2C)
            nq, nk = norm[:, :c].view(n, heads, ch), norm[:, c:].view(n, heads, ch)
            logits = gram / (nq[:, :, :, None] * nk[:, :, None, :])
            attn = (logits * self.temperature.float()[None]).softmax(dim=-1)  # (N, heads, ch, ch)
            # project_out folded into the block-diagonal attention map: out = v (W_p A)^T, one GEMM
            # over the pixels; W_p A restricted to head h's columns is W_p[:, head h] A_h.
            wp = self.project_out.weight.float().reshape(c, heads, ch).transpose(0, 1)  # (heads, C, ch)
            mix = torch.matmul(wp[None], attn).transpose(1, 2).reshape(n, c, c)
        v = t[:, :, 2 * c :]
        out = torch.matmul(v, mix.transpose(1, 2).to(v.dtype))
        if self.project_out.bias is not None:
            out = out + self.project_out.bias.to(out.dtype)
        return out.reshape(n, h, w, c).permute(0, 3, 1, 2)


class FeedForward(nn.Module):
    """GDFN: 1x1 expand to 2 x hidden, depthwise 3x3, GELU(x1) * x2 gate, 1x1 back to C."""

    def __init__(self, dim: int, ffn_expansion_factor: float, bias: bool = False):
        super().__init__()
        hidden = int(dim * ffn_expansion_factor)
        self.project_in = nn.Conv2d(dim, hidden * 2, kernel_size=1, bias=bias)
        self.dwconv = nn.Conv2d(
            hidden * 2, hidden * 2, kernel_size=3, padding=1, groups=hidden * 2, bias=bias
        )
        self.project_out = nn.Conv2d(hidden, dim, kernel_size=1, bias=bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # The two halves run as separate convolutions (same weights, sliced) so that each half is a
        # contiguous tensor: the gate GELU(x1) * x2 is then a fast elementwise op in channels-last.
        hid = self.project_out.in_channels
        w_in, w_dw = self.project_in.weight, self.dwconv.weight
        b_in, b_dw = self.project_in.bias, self.dwconv.bias
        halves = []
        for part in (slice(0, hid), slice(hid, 2 * hid)):
            y = F.conv2d(x, w_in[part], None if b_in is None else b_in[part])
            halves.append(
                F.conv2d(y, w_dw[part], None if b_dw is None else b_dw[part], padding=1, groups=hid)
            )
        return self.project_out(gelu_gate(halves[0], halves[1]))


def gelu_gate(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """GELU(a) * b (exact erf GELU) for N x C x H x W tensors of the same shape and memory format.

    Channels-last tensors are processed through their NHWC views: torch's GELU on a channels-last
    NCHW tensor takes a slow non-vectorised path (3-5x slower on CPU) while the NHWC view is plain
    contiguous. Without autograd the product is taken in place.
    """
    if a.is_contiguous(memory_format=torch.channels_last) and not a.is_contiguous():
        a, b, nhwc = a.permute(0, 2, 3, 1), b.permute(0, 2, 3, 1), True
    else:
        nhwc = False
    g = F.gelu(a)
    g = g * b if torch.is_grad_enabled() and (g.requires_grad or b.requires_grad) else g.mul_(b)
    return g.permute(0, 3, 1, 2) if nhwc else g


class TransformerBlock(nn.Module):
    """``x + MDTA(LN1(x))`` then ``x + GDFN(LN2(x))``; C channels in and out, any H x W."""

    def __init__(
        self,
        dim: int,
        num_heads: int = 4,
        ffn_expansion_factor: float = 2.66,
        bias: bool = False,
        layer_norm: str = "WithBias",
    ):
        super().__init__()
        self.norm1 = LayerNorm(dim, layer_norm)
        self.attn = Attention(dim, num_heads, bias)
        self.norm2 = LayerNorm(dim, layer_norm)
        self.ffn = FeedForward(dim, ffn_expansion_factor, bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.norm1(x))
        return x + self.ffn(self.norm2(x))


class ResidualBlocks(nn.Module):
    """The official ``CEB`` / ``RDB`` wrapper: ``x + extract(x)``, ``extract`` a stack of blocks."""

    def __init__(self, dim: int, num_blocks: int, num_heads: int = 4, ffn_expansion_factor: float = 2.66):
        super().__init__()
        self.extract = nn.Sequential(
            *[TransformerBlock(dim, num_heads, ffn_expansion_factor) for _ in range(num_blocks)]
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.extract(x)
