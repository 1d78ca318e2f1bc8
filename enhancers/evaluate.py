"""Enhancers measured as images on dark/day pairs: mean brightness, PSNR and SSIM against daylight.

A pairs folder holds ``dark/NAME.png`` and ``day/NAME.png`` (the same scene at night and in daylight,
BGR as OpenCV reads it), e.g. ``nighttrack data chain-pairs enhancer-pairs`` or ``nighttrack data
dark-images`` writes it. Scores are computed in RGB float64 in [0, 1]: PSNR with a peak of 1, SSIM of
scikit-image over the three channels (data range 1).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from nighttrack.errors import MissingDataError
from nighttrack.io import read_image
from nighttrack.stage import bgr_to_tensor


@dataclass(frozen=True)
class EnhancerScore:
    """One row: ``name``; mean over pairs of the output's ``brightness`` (mean of RGB in [0, 1]),
    ``psnr`` (dB) and ``ssim`` against the daylight frame."""

    name: str
    brightness: float
    psnr: float
    ssim: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def load_dark_day_pairs(root: str | os.PathLike) -> list[tuple[str, torch.Tensor, np.ndarray]]:
    """``(name, dark, day)`` per pair of ``root``: ``dark`` a 1 x 3 x H x W RGB [0, 1] tensor, ``day``
    the H x W x 3 BGR uint8 frame; sorted by name.

    Raises:
        MissingDataError: no ``dark/*.png``, or a dark frame without its ``day/`` frame.
    """
    root = Path(root)
    names = sorted(p.name for p in (root / "dark").glob("*.png"))
    if not names:
        raise MissingDataError(f"{root}/dark: no .png pairs (expected dark/NAME.png and day/NAME.png)")
    pairs = []
    for name in names:
        if not (root / "day" / name).is_file():
            raise MissingDataError(f"{root}/day/{name}: missing (the daylight frame of dark/{name})")
        pairs.append((name, bgr_to_tensor(read_image(root / "dark" / name)), read_image(root / "day" / name)))
    return pairs


def image_scores(output_rgb: np.ndarray, day_bgr: np.ndarray) -> tuple[float, float, float]:
    """``(brightness, psnr, ssim)`` of one output (H x W x 3 RGB float in [0, 1]) against the daylight
    frame (H x W x 3 BGR uint8)."""
    from skimage.metrics import structural_similarity

    out = np.asarray(output_rgb, dtype=np.float64)
    ref = day_bgr[:, :, ::-1].astype(np.float64) / 255.0
    if out.shape != ref.shape:
        raise ValueError(f"output {out.shape} and daylight frame {ref.shape} differ in shape")
    mse = float(np.mean((out - ref) ** 2))
    psnr = 10.0 * np.log10(1.0 / max(mse, 1e-12))
    ssim = float(structural_similarity(out, ref, channel_axis=2, data_range=1.0))
    return float(out.mean()), float(psnr), ssim


@torch.inference_mode()
def score_enhancer(
    name: str, stage: torch.nn.Module, pairs: Sequence[tuple[str, torch.Tensor, np.ndarray]]
) -> EnhancerScore:
    """Mean brightness, PSNR and SSIM of ``stage`` (RGB [0, 1] in and out) over ``pairs``."""
    scores = []
    for _, dark, day in pairs:
        out = stage(dark)[0].permute(1, 2, 0).float().numpy()
        scores.append(image_scores(out, day))
    b, p, s = (float(np.mean(v)) for v in zip(*scores))
    return EnhancerScore(name, b, p, s)


def daylight_brightness(pairs: Sequence[tuple[str, torch.Tensor, np.ndarray]]) -> float:
    """Mean brightness of the daylight frames (RGB in [0, 1])."""
    return float(np.mean([day.mean() / 255.0 for _, _, day in pairs]))


def scores_table(rows: Sequence[EnhancerScore]) -> str:
    """A Markdown table of the rows, 3 decimals."""
    width = max(28, *(len(r.name) for r in rows)) if rows else 28
    lines = [f"| {'enhancer':<{width}} | mean brightness | PSNR (dB) | SSIM  |",
             "|" + "-" * (width + 2) + "|-----------------|-----------|-------|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r.name:<{width}} | {r.brightness:15.3f} | {r.psnr:9.3f} | {r.ssim:.3f} |")
    return "\n".join(lines)
