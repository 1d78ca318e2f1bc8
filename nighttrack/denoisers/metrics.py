"""Image quality against the clean image: PSNR and SSIM (kornia), on RGB [0, 1], no border crop."""

from __future__ import annotations

import torch

#: SSIM window (Restormer / BasicSR use 11 with a Gaussian of sigma 1.5, as kornia does).
SSIM_WINDOW = 11


def psnr(x: torch.Tensor, y: torch.Tensor) -> float:
    """PSNR in dB of N x 3 x H x W images in [0, 1] (mean over the batch of per-image PSNR)."""
    import kornia

    x, y = x.float().clamp(0, 1), y.float()
    return float(
        torch.stack([kornia.metrics.psnr(x[i : i + 1], y[i : i + 1], 1.0) for i in range(len(x))]).mean()
    )


def ssim(x: torch.Tensor, y: torch.Tensor) -> float:
    """Mean SSIM of N x 3 x H x W images in [0, 1] (kornia, 11 x 11 Gaussian window)."""
    import kornia

    return float(kornia.metrics.ssim(x.float().clamp(0, 1), y.float(), SSIM_WINDOW).mean())
