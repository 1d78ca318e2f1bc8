"""Denoiser quality and speed on noisy/clean pairs: PSNR, SSIM (kornia) and milliseconds per image."""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from ..stage import bgr_to_tensor
from .data import find_pairs, load_pair
from .metrics import psnr, ssim

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DenoiserScore:
    """One row: ``name`` (``noisy`` for the input itself), mean PSNR (dB), mean SSIM, ms per image."""

    name: str
    psnr: float
    ssim: float
    ms_per_image: float
    images: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def load_split(
    data: str | Path, split: str = "val", limit: int = 0
) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(noisy, clean) tensors, 1 x 3 x H x W RGB [0, 1], of the first ``limit`` pairs (0: all)."""
    pairs = find_pairs(data, split)
    out = []
    for a, b in pairs[: limit or None]:
        n, c = load_pair(a, b)
        out.append((bgr_to_tensor(n), bgr_to_tensor(c)))
    return out


@torch.inference_mode()
def score(
    name: str, stage: torch.nn.Module | None, images: Sequence[tuple[torch.Tensor, torch.Tensor]]
) -> DenoiserScore:
    """Run ``stage`` (None: the noisy input) on every image; PSNR/SSIM per image, averaged."""
    ps, ss, elapsed = [], [], 0.0
    for noisy, clean in images:
        t = time.perf_counter()
        out = noisy if stage is None else stage(noisy)
        elapsed += time.perf_counter() - t
        ps.append(psnr(out, clean))
        ss.append(ssim(out, clean))
    n = len(images)
    return DenoiserScore(
        name, sum(ps) / n, sum(ss) / n, 1000.0 * elapsed / n if stage is not None else 0.0, n
    )


def table(rows: Sequence[DenoiserScore]) -> str:
    """Fixed-width text table, 3 decimals."""
    width = max(12, *(len(r.name) for r in rows))
    lines = [f"{'denoiser':<{width}}  {'PSNR dB':>8}  {'SSIM':>6}  {'ms/img':>9}  {'images':>6}"]
    for r in rows:
        lines.append(f"{r.name:<{width}}  {r.psnr:8.3f}  {r.ssim:6.3f}  {r.ms_per_image:9.3f}  {r.images:6d}")
    return "\n".join(lines)
