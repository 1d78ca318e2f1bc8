"""A faithful eager CGDenoiser forward written independently from the spec (cgdenoiser.md §3-4).

The parity reference for the tests and the speed reference of ``nighttrack bench --part denoisers``. It reads
parameters from a state_dict by their official keys and does every step the plain way, as the official
code does: LayerNorm by mean/variance over a (B, HW, C) view, attention per head with an explicit
softmax, MKCR as 20 separate depthwise convolutions followed by the ConvTranspose2d integration, NCHW
fp32. Its kernel learner needs the condition map at the configuration's ``condition_input`` size: 64 x 64
(the official 256 x 256 geometry) or 16 x 16 (a 64 x 64 input for ``condition_input`` 16).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def _ln(x, p, key):
    b, c, h, w = x.shape
    t = x.permute(0, 2, 3, 1).reshape(b, h * w, c)
    mu = t.mean(-1, keepdim=True)
    var = ((t - mu) ** 2).mean(-1, keepdim=True)
    t = (t - mu) / torch.sqrt(var + 1e-5) * p[key + ".body.weight"] + p[key + ".body.bias"]
    return t.reshape(b, h, w, c).permute(0, 3, 1, 2)


def _attn(x, p, key, heads):
    b, c, h, w = x.shape
    qkv = F.conv2d(x, p[key + ".qkv.weight"])
    qkv = F.conv2d(qkv, p[key + ".qkv_dwconv.weight"], padding=1, groups=3 * c)
    q, k, v = qkv[:, :c], qkv[:, c : 2 * c], qkv[:, 2 * c :]
    outs = []
    ch = c // heads
    for i in range(heads):
        qi = q[:, i * ch : (i + 1) * ch].reshape(b, ch, h * w)
        ki = k[:, i * ch : (i + 1) * ch].reshape(b, ch, h * w)
        vi = v[:, i * ch : (i + 1) * ch].reshape(b, ch, h * w)
        qi = qi / qi.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        ki = ki / ki.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        logits = torch.bmm(qi, ki.transpose(1, 2)) * p[key + ".temperature"][i]
        a = torch.exp(logits - logits.max(-1, keepdim=True).values)
        a = a / a.sum(-1, keepdim=True)
        outs.append(torch.bmm(a, vi).reshape(b, ch, h, w))
    return F.conv2d(torch.cat(outs, 1), p[key + ".project_out.weight"])


def _ffn(x, p, key):
    y = F.conv2d(x, p[key + ".project_in.weight"])
    y = F.conv2d(y, p[key + ".dwconv.weight"], padding=1, groups=y.shape[1])
    half = y.shape[1] // 2
    gelu = 0.5 * y[:, :half] * (1 + torch.erf(y[:, :half] / 2**0.5))
    return F.conv2d(gelu * y[:, half:], p[key + ".project_out.weight"])


def _blocks(x, p, key, n, heads):
    if n == 0:  # a stage without blocks (small-fast's decoder) adds nothing
        return x
    y = x
    for i in range(n):
        k = f"{key}.extract.{i}"
        y = y + _attn(_ln(y, p, k + ".norm1"), p, k + ".attn", heads)
        y = y + _ffn(_ln(y, p, k + ".norm2"), p, k + ".ffn")
    return x + y


def _conv(x, p, key, **kw):
    return F.conv2d(x, p[key + ".weight"], p[key + ".bias"], **kw)


def _down(x, p, key):
    return _conv(F.pixel_unshuffle(_conv(x, p, key + ".body.0", padding=1), 2), p, key + ".body.2", padding=1)


def _up(x, p, key):
    return _conv(F.pixel_shuffle(_conv(x, p, key + ".body.0", padding=1), 2), p, key + ".body.2", padding=1)


def reference_forward(
    p: dict[str, torch.Tensor], cfg, noisy: torch.Tensor, z_x: torch.Tensor, z_k: torch.Tensor | None = None
) -> torch.Tensor:
    """D_x (N x 3 x H x W) for given latents; ``p`` a state_dict with official keys, ``cfg`` a CGDConfig."""
    heads = cfg.num_heads
    if cfg.nrtc:
        c0 = _conv(noisy, p, "ce.expand", padding=1)
        a = _blocks(c0, p, "ce.ce1", cfg.ce_blocks[0], heads)
        c1 = _down(a, p, "ce.down1") + F.pixel_unshuffle(c0, 2)
        c = _blocks(c1, p, "ce.ce2", cfg.ce_blocks[1], heads)
        c2 = _down(c, p, "ce.down2") + F.pixel_unshuffle(c1, 2)
        cond = c2 + F.pixel_unshuffle(c0, 4)
    else:
        e = F.gelu(_conv(noisy, p, "ce.expand", padding=1))
        cond = _down(F.gelu(_down(e, p, "ce.down1")), p, "ce.down2")
    r0 = _conv(torch.cat([cond, z_x], 1), p, "residual_decoder.align", padding=1)
    a = _blocks(r0, p, "residual_decoder.rd1", cfg.decoder_blocks[0], heads)
    r1 = _up(a, p, "residual_decoder.up1") + F.pixel_shuffle(r0, 2)
    c = _blocks(r1, p, "residual_decoder.rd2", cfg.decoder_blocks[1], heads)
    r2 = _up(c, p, "residual_decoder.up2") + F.pixel_shuffle(r1, 2)
    noise = _conv(r2 + F.pixel_shuffle(r0, 4), p, "residual_decoder.compress", padding=1)
    d_x = noisy - noise
    if not cfg.mkcr:
        return d_x
    # Kernel learner: valid strided convs with ReLU, four on the official 64 x 64 condition map, two on
    # a 16 x 16 one (condition_input 16); the caller's input size gives a condition map of that size.
    h = cond
    strides = {64: (2, 2, 2, 1), 16: (2, 2)}[cfg.condition_input]
    for i, stride in enumerate(strides):
        idx = 2 * i
        h = F.relu(_conv(h, p, f"kernel_learner.condition_kernelize.{idx}", stride=stride))
    f = torch.cat([z_k, h], 1).reshape(noisy.shape[0], -1)
    f = F.relu(F.linear(f, p["kernel_learner.fc1.weight"], p["kernel_learner.fc1.bias"]))
    f = F.linear(f, p["kernel_learner.fc2.weight"], p["kernel_learner.fc2.bias"])
    kernels = f.reshape(noisy.shape[0], 3 * cfg.kernel_num, 3, 3)
    # MKCR: 20 per-sample depthwise cross-correlations, then the 1x1 transposed-conv integration.
    b, _, hh, ww = d_x.shape
    maps = [d_x]
    for i in range(cfg.kernel_num):
        ki = kernels[:, 3 * i : 3 * i + 3].reshape(b * 3, 1, 3, 3)
        maps.append(
            F.conv2d(d_x.reshape(1, b * 3, hh, ww), ki, padding=1, groups=b * 3).reshape(b, 3, hh, ww)
        )
    return F.conv_transpose2d(torch.cat(maps, 1), p["refinement.down.weight"], p["refinement.down.bias"])
