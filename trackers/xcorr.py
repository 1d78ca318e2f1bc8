"""Depthwise cross-correlation (each search channel against the same template channel).

Shapes: search B x C x Hx x Wx, kernel B x C x Hz x Wz -> B x C x (Hx-Hz+1) x (Wx-Wz+1).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def xcorr_depthwise(search: torch.Tensor, kernel: torch.Tensor) -> torch.Tensor:
    """Depthwise correlation as one grouped convolution over (batch x channel) groups."""
    b, c = kernel.shape[:2]
    x = search.reshape(1, b * c, search.shape[2], search.shape[3])
    k = kernel.reshape(b * c, 1, kernel.shape[2], kernel.shape[3])
    out = F.conv2d(x, k, groups=b * c)
    return out.reshape(b, c, out.shape[2], out.shape[3])


def xcorr_depthwise_loops(search: torch.Tensor, kernel: torch.Tensor) -> torch.Tensor:
    """Reference: the same correlation written as explicit loops over batch and channel (tests only)."""
    b, c, hz, wz = kernel.shape
    ho, wo = search.shape[2] - hz + 1, search.shape[3] - wz + 1
    out = search.new_zeros(b, c, ho, wo)
    for i in range(b):
        for j in range(c):
            out[i, j] = F.conv2d(search[i : i + 1, j : j + 1], kernel[i : i + 1, j : j + 1])[0, 0]
    return out
