"""Building blocks of CGDenoiser: fast paths against the plain torch ops they replace."""

from __future__ import annotations

import shutil

import pytest
import torch
import torch.nn.functional as F

from nighttrack.denoisers import build_denoiser
from nighttrack.denoisers.blocks import (
    _COMPILED,
    PixelUnshuffle,
    attention_mix,
    layer_norm_nhwc,
    set_kernels,
)
from nighttrack.errors import InputContractError


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
@pytest.mark.parametrize(("channels", "size", "factor"), [(16, 64, 2), (16, 64, 4), (64, 32, 2), (3, 16, 4)])
@pytest.mark.parametrize("channels_last", [True, False])
def test_pixel_unshuffle_is_exact(dtype, channels, size, factor, channels_last):
    x = torch.randn(2, channels, size, size).to(dtype)
    if channels_last:
        x = x.contiguous(memory_format=torch.channels_last)
    y = PixelUnshuffle(factor)(x)
    assert torch.equal(y, F.pixel_unshuffle(x, factor))  # a permutation: bit-exact
    assert y.dtype == dtype
    assert y.is_contiguous(memory_format=torch.channels_last) == channels_last
    with torch.autocast("cpu", dtype=torch.bfloat16):  # autocast must not round an fp32 permutation
        assert PixelUnshuffle(factor)(x).dtype == dtype


def test_pixel_unshuffle_passes_gradients():
    with torch.inference_mode():  # the cached one-hot weights first built in inference mode...
        PixelUnshuffle(2)(torch.randn(1, 4, 8, 8).contiguous(memory_format=torch.channels_last))
    # ...must still serve training.
    x = torch.randn(1, 4, 8, 8).contiguous(memory_format=torch.channels_last).requires_grad_()
    (PixelUnshuffle(2)(x) * torch.arange(256.0).view(1, 16, 4, 4)).sum().backward()
    ref = torch.randn(1, 4, 8, 8).requires_grad_()
    with torch.no_grad():
        ref.copy_(x)
    (F.pixel_unshuffle(ref, 2) * torch.arange(256.0).view(1, 16, 4, 4)).sum().backward()
    assert torch.equal(x.grad, ref.grad)


def _mdta_per_head(t, temperature, w_proj, heads):
    """Restormer's MDTA map written out per head: normalise, q k^T, softmax, then project_out."""
    n, hw, c3 = t.shape
    c = c3 // 3
    ch = c // heads
    q, k = t[..., :c].transpose(1, 2), t[..., c : 2 * c].transpose(1, 2)  # (N, C, HW)
    maps = []
    for h in range(heads):
        qh = F.normalize(q[:, h * ch : (h + 1) * ch], dim=-1)
        kh = F.normalize(k[:, h * ch : (h + 1) * ch], dim=-1)
        maps.append((qh @ kh.transpose(1, 2) * temperature[h]).softmax(-1))
    block = torch.block_diag(*[m[0] for m in maps])[None]  # (1, C, C), N = 1
    return w_proj.view(c, c) @ block  # out = (W_p A) v


@pytest.mark.parametrize(("channels", "heads"), [(16, 4), (64, 4), (12, 1)])
def test_attention_mix_matches_per_head_attention(channels, heads):
    torch.manual_seed(0)
    t = torch.randn(1, 300, 3 * channels)
    temperature = torch.rand(heads, 1, 1) + 0.5
    w_proj = torch.randn(channels, channels, 1, 1)
    ours = attention_mix(t, temperature, w_proj, heads)
    ref = _mdta_per_head(t, temperature, w_proj, heads)
    assert torch.allclose(ours, ref, atol=1e-5, rtol=1e-5)


needs_compiler = pytest.mark.skipif(
    shutil.which("g++") is None and shutil.which("gcc") is None, reason="no C++ compiler for inductor"
)


def _twins(compile: str, **options):
    """An eager tiny cgd stage and a compiled one with the same random weights."""
    torch.manual_seed(0)
    options = {"weights": "random", "config": "tiny", "resolution": "native", **options}
    eager = build_denoiser("cgd", **options)
    compiled = build_denoiser("cgd", **options, compile=compile)
    compiled.net.load_state_dict(eager.net.state_dict())
    return eager, compiled


@needs_compiler
def test_compiled_kernels_match_eager():
    eager, compiled = _twins("kernels")
    x = torch.rand(1, 3, 48, 48)
    with torch.no_grad():
        ours, ref = compiled(x), eager(x)
    assert not any(k.failed for k in _COMPILED.values())
    assert torch.allclose(ours, ref, atol=1e-5)
    # The kernels are pure functions: compiled and eager agree on their own too.
    v = torch.randn(1, 12, 12, 16)
    w, b = torch.randn(16), torch.randn(16)
    assert torch.allclose(_COMPILED["layer_norm"](v, w, b), layer_norm_nhwc(v, w, b), atol=1e-5)
    set_kernels(compiled.net, "eager")
    with torch.no_grad():
        assert torch.equal(compiled(x), ref)


@needs_compiler
def test_compiled_network_matches_eager_and_follows_new_weights():
    eager, frozen = _twins("network")
    x = torch.rand(1, 3, 32, 32)
    with torch.no_grad():
        assert torch.allclose(frozen(x), eager(x), atol=1e-5)
        assert not frozen._compiled.failed
        # New weights after compilation: the frozen constants must not be reused.
        for p in eager.net.parameters():
            p.mul_(0.5)
        frozen.net.load_state_dict(eager.net.state_dict())
        assert torch.allclose(frozen(x), eager(x), atol=1e-5)


@needs_compiler
def test_compiled_network_in_bf16_is_finite_and_close():
    # torch.compile(options={"freezing": True}) once turned a bf16 network into NaNs (see compiling.py).
    eager, frozen = _twins("network", precision="bf16")
    x = torch.rand(1, 3, 32, 32)
    with torch.no_grad():
        ours, ref = frozen(x), eager(x)
    assert torch.isfinite(ours).all()
    assert (ours - ref).abs().max() < 0.05


def test_unknown_modes_are_rejected():
    stage = build_denoiser("cgd", weights="random", config="tiny")
    with pytest.raises(ValueError, match="kernels"):
        set_kernels(stage.net, "fast")
    with pytest.raises(InputContractError, match="compile"):
        build_denoiser("cgd", weights="random", config="tiny", compile="graph")
