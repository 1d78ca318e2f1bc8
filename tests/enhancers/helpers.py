"""Fixtures shared by the enhancer tests: the spec's synthetic dark image (specs/enhancers.md §1.2)."""

from __future__ import annotations

import torch


def synthetic_dark(h: int = 96, w: int = 120) -> torch.Tensor:
    """1 x 3 x H x W RGB in [0, 1]: a smooth ramp plus a sine/cosine texture (mean 0.125999 at 96 x 120)."""
    rows = torch.arange(h, dtype=torch.float32)[:, None]
    cols = torch.arange(w, dtype=torch.float32)[None, :]
    base = 0.03 + 0.12 * rows / (h - 1) + 0.10 * cols / (w - 1)
    tex = 0.03 * torch.sin(rows / 3) * torch.cos(cols / 5)
    return torch.stack([base + tex, 0.9 * base + tex, 0.8 * base - 0.5 * tex]).clamp(0, 1)[None]
