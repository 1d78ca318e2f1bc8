"""Denoiser quality and speed on noisy/clean pairs: PSNR, SSIM (kornia), milliseconds per image and,
with a frozen feature network (a tracker's backbone), the fraction of the feature error left."""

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
from .train import Features, feature_distance

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DenoiserScore:
    """One row: ``name`` (``noisy`` for the input itself), mean PSNR (dB), mean SSIM, ms per image.

    ``feature_left``: with a feature network, the summed squared feature difference to the clean images
    over all images, as a fraction of the noisy input's (1: no better than the input, 0: the clean
    features; ``None`` without a feature network).
    """

    name: str
    psnr: float
    ssim: float
    ms_per_image: float
    images: int
    feature_left: float | None = None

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
    name: str,
    stage: torch.nn.Module | None,
    images: Sequence[tuple[torch.Tensor, torch.Tensor]],
    features: Features | None = None,
) -> DenoiserScore:
    """Run ``stage`` (None: the noisy input) on every image; PSNR/SSIM per image, averaged.

    ``features``: a frozen feature network (RGB [0, 1] N x 3 x H x W -> maps, e.g.
    :func:`nighttrack.commands.train_denoiser.tracker_features`); then ``feature_left`` is
    sum_i d(out_i, clean_i) / sum_i d(noisy_i, clean_i), d the summed squared map difference of the
    training's feature term. Pooled over images (not a mean of ratios) so that near-clean images,
    whose input error is tiny, do not dominate it.
    """
    ps, ss, elapsed = [], [], 0.0
    left, base = 0.0, 0.0
    for noisy, clean in images:
        t = time.perf_counter()
        out = noisy if stage is None else stage(noisy)
        elapsed += time.perf_counter() - t
        ps.append(psnr(out, clean))
        ss.append(ssim(out, clean))
        if features is not None:
            d_in = float(feature_distance(features, noisy, clean))
            left += d_in if stage is None else float(feature_distance(features, out, clean))
            base += d_in
    n = len(images)
    return DenoiserScore(
        name,
        sum(ps) / n,
        sum(ss) / n,
        1000.0 * elapsed / n if stage is not None else 0.0,
        n,
        (left / base if base > 0 else 0.0) if features is not None else None,
    )


def table(rows: Sequence[DenoiserScore]) -> str:
    """Fixed-width text table, 3 decimals."""
    width = max(12, *(len(r.name) for r in rows))
    feat = any(r.feature_left is not None for r in rows)
    head = f"{'denoiser':<{width}}  {'PSNR dB':>8}  {'SSIM':>6}  {'ms/img':>9}  {'images':>6}"
    lines = [head + ("  feature error left" if feat else "")]
    for r in rows:
        line = f"{r.name:<{width}}  {r.psnr:8.3f}  {r.ssim:6.3f}  {r.ms_per_image:9.3f}  {r.images:6d}"
        if feat:
            line += f"  {r.feature_left:18.3f}" if r.feature_left is not None else f"  {'-':>18}"
        lines.append(line)
    return "\n".join(lines)
