"""Small fixtures for the tracker tests: a synthetic sequence and official-style state_dicts."""

from __future__ import annotations

import numpy as np
import torch


def synthetic_sequence(n: int = 6, size=(160, 120), seed: int = 0, start=(20.0, 30.0), step=(7.0, 3.0)):
    """Frames (H x W x 3 uint8 BGR) with a textured 30 x 24 target moving by ``step`` px per frame,
    starting near the left border (so the crops pad), and the (x, y, w, h) ground truth."""
    rng = np.random.default_rng(seed)
    w, h = size
    background = rng.integers(40, 90, (h, w, 3), dtype=np.uint8)
    target = rng.integers(120, 255, (24, 30, 3), dtype=np.uint8)
    frames, boxes = [], []
    for i in range(n):
        x = int(start[0] + step[0] * i)
        y = int(start[1] + step[1] * i)
        f = background.copy()
        f[y : y + 24, x : x + 30] = target
        frames.append(f)
        boxes.append((float(x), float(y), 30.0, 24.0))
    return frames, boxes


def randomise(net: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    """Give every BN non-trivial running statistics (so eval mode is not the identity) and fixed weights."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.copy_(torch.randn(m.running_mean.shape, generator=g) * 0.1)
                m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
                m.weight.copy_(torch.rand(m.weight.shape, generator=g) + 0.5)
                m.bias.copy_(torch.randn(m.bias.shape, generator=g) * 0.1)
    return net.eval()
