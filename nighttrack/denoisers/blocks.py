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

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from ..compiling import LazyCompiled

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
        return kernel(self, "layer_norm")(x.permute(0, 2, 3, 1), self.weight, self.bias).permute(0, 3, 1, 2)


def layer_norm_nhwc(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """LayerNorm over the last axis of an N x H x W x C tensor (biased variance, LN_EPS)."""
    # The width from the weight, not from x: the ONNX exporter needs a constant normalized_shape, and a
    # traced x.shape with dynamic spatial axes is not one.
    return F.layer_norm(x, (weight.shape[0],), weight, bias, LN_EPS)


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
        qkv = self.qkv_dwconv(self.qkv(x))
        # Pixels x channels view (no copy for channels-last tensors).
        t = qkv.permute(0, 2, 3, 1).reshape(n, h * w, 3 * c)
        with torch.autocast(device_type=x.device.type, enabled=False):
            mix = kernel(self, "attention_mix")(
                t, self.temperature.float(), self.project_out.weight.float(), self.num_heads
            )
        v = t[:, :, 2 * c :]
        out = torch.matmul(v, mix.transpose(1, 2).to(v.dtype))
        if self.project_out.bias is not None:
            out = out + self.project_out.bias.to(out.dtype)
        return out.reshape(n, h, w, c).permute(0, 3, 1, 2)


def attention_mix(
    t: torch.Tensor, temperature: torch.Tensor, w_proj: torch.Tensor, heads: int
) -> torch.Tensor:
    """The MDTA map with ``project_out`` folded in: out = v @ mix^T (fp32, N x C x C).

    Args:
        t: N x HW x 3C, the [q, k, v] channels of each pixel (any float dtype; q, k are used).
        temperature: heads x 1 x 1 (fp32). w_proj: C x C x 1 x 1, the ``project_out`` weight (fp32).

    softmax(T * q.k / (|q| |k|)) per head is exactly the attention of L2-normalised q and k (F.normalize
    clamps the norm at QK_EPS). In fp32, only the heads' diagonal blocks of q^T k are computed (one
    batched GEMM over the pixels, (N, heads, C/heads, C/heads)); the squared norms are a column sum of
    the contiguous fp32 copy. The folded map W_p A restricted to head h's columns is W_p[:, head h] A_h.
    """
    n, _, c3 = t.shape
    c = c3 // 3
    ch = c // heads
    qk = t[:, :, : 2 * c].float()  # (N, HW, 2C) contiguous
    blocks = qk.unflatten(2, (2 * heads, ch))  # (N, HW, 2 heads, ch): the q heads, then the k heads
    gram = torch.matmul(blocks[:, :, :heads].permute(0, 2, 3, 1), blocks[:, :, heads:].transpose(1, 2))
    norm = qk.square().sum(dim=1).sqrt().clamp_min(QK_EPS)  # (N, 2C)
    nq, nk = norm[:, :c].view(n, heads, ch), norm[:, c:].view(n, heads, ch)
    logits = gram / (nq[:, :, :, None] * nk[:, :, None, :])
    attn = (logits * temperature[None]).softmax(dim=-1)  # (N, heads, ch, ch)
    wp = w_proj.reshape(c, heads, ch).transpose(0, 1)  # (heads, C, ch)
    return torch.matmul(wp[None], attn).transpose(1, 2).reshape(n, c, c)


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
    """The official ``CEB`` / ``RDB`` wrapper: ``x + extract(x)``, ``extract`` a stack of blocks.

    With 0 blocks (a configuration without that stage's transformer, e.g. ``small-fast``'s decoder) it is
    the identity, not ``2 x``: a stage with no blocks adds nothing.
    """

    def __init__(self, dim: int, num_blocks: int, num_heads: int = 4, ffn_expansion_factor: float = 2.66):
        super().__init__()
        self.extract = nn.Sequential(
            *[TransformerBlock(dim, num_heads, ffn_expansion_factor) for _ in range(num_blocks)]
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not len(self.extract):
            return x
        return x + self.extract(x)


class PixelUnshuffle(nn.PixelUnshuffle):
    """``nn.PixelUnshuffle`` (C x H x W -> C r^2 x H/r x W/r) run as a one-hot strided convolution on CPU.

    torch's pixel_unshuffle on a channels-last CPU tensor is a slow gather (about 4 ms for 16 x 256 x 256
    bf16); the same permutation as a convolution with 0/1 weights runs on the oneDNN kernels and is
    exact (every output is one input times 1 plus zeros). Same output, same memory format; no
    parameters, so checkpoints are unaffected. Dense weights for bf16 with r = 2 (fastest); grouped
    weights otherwise, because oneDNN's bf16 dense convolution with 16 input channels, kernel 4 and
    stride 4 returns wrong values in torch 2.13 (a test checks exactness for every case used).
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.device.type != "cpu" or x.dtype not in (torch.float32, torch.bfloat16) or x.ndim != 4:
            return super().forward(x)
        if not x.is_contiguous(memory_format=torch.channels_last):
            return super().forward(x)
        if torch.jit.is_tracing():  # ONNX export: the plain op exports (DepthToSpace); the cache would not
            return super().forward(x)
        r, c = self.downscale_factor, x.shape[1]
        dense = x.dtype == torch.bfloat16 and r == 2
        if torch.compiler.is_compiling():  # built in the graph (a constant once weights are frozen)
            weight = _one_hot_weight(c, r, dense).to(x.dtype)
        else:
            weight = _one_hot_unshuffle(c, r, dense, x.dtype)
        with torch.autocast(device_type="cpu", enabled=False):  # keep the input's dtype: a pure permutation
            return F.conv2d(x, weight, stride=r, groups=1 if dense else c)


_ONE_HOT: dict[tuple[int, int, bool, torch.dtype], torch.Tensor] = {}


def _one_hot_weight(c: int, r: int, dense: bool) -> torch.Tensor:
    """0/1 weights mapping input channel i, offset (u, v) to output channel i r^2 + u r + v (fp32)."""
    out = torch.arange(c * r * r)
    w = torch.zeros(c * r * r, c if dense else 1, r, r)
    w[out, out // (r * r) if dense else 0, (out % (r * r)) // r, out % r] = 1.0
    return w


def _one_hot_unshuffle(c: int, r: int, dense: bool, dtype: torch.dtype) -> torch.Tensor:
    """:func:`_one_hot_weight` in ``dtype``, cached."""
    key = (c, r, dense, dtype)
    if key not in _ONE_HOT:
        # A normal tensor even when first built under inference_mode, so that training can use it later.
        with torch.inference_mode(False):
            _ONE_HOT[key] = _one_hot_weight(c, r, dense).to(dtype)
    return _ONE_HOT[key]


#: Kernel sets of the blocks: ``eager`` (plain torch ops) or ``compiled`` (``torch.compile``d pure
#: functions, inference only; falls back to eager where compilation is unavailable).
KERNEL_MODES = ("eager", "compiled")


_EAGER: dict[str, Callable] = {
    "layer_norm": layer_norm_nhwc,
    "attention_mix": attention_mix,
}
_COMPILED = {name: LazyCompiled(fn, detach=True) for name, fn in _EAGER.items()}


def kernel(module: nn.Module, name: str) -> Callable:
    """The implementation of pure function ``name`` that ``module`` uses now.

    The compiled one only when the module was switched to ``compiled`` (:func:`set_kernels`) and
    autograd is off: training always runs the eager functions.
    """
    if getattr(module, "kernels", "eager") == "compiled" and not torch.is_grad_enabled():
        return _COMPILED[name]
    return _EAGER[name]


def set_kernels(model: nn.Module, mode: str) -> nn.Module:
    """Switch every LayerNorm and attention of ``model`` to ``eager`` or ``compiled`` kernels (in place)."""
    if mode not in KERNEL_MODES:
        raise ValueError(f"kernels: expected one of {KERNEL_MODES}, got {mode!r}")
    for m in model.modules():
        if isinstance(m, (WithBiasLayerNorm, Attention)):
            m.kernels = mode
    return model
