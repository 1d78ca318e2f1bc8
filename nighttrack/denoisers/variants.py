"""The registered CGDenoiser ablation variants: ``cgd-mkcr`` (MKCR only) and ``cgd-nrtc`` (NRTC only)."""

from __future__ import annotations

import os
from typing import Any

from .build import build_cgd
from .stage import CGDStage


def build_cgd_mkcr(weights: str | os.PathLike | None = None, **options: Any) -> CGDStage:
    """CGDenoiser with MKCR and a plain convolutional conditionaliser (``nrtc=False``)."""
    stage = build_cgd(weights, variant="mkcr", **options)
    stage.name = "cgd-mkcr"
    return stage


def build_cgd_nrtc(weights: str | os.PathLike | None = None, **options: Any) -> CGDStage:
    """CGDenoiser with NRTC and no kernel learner / MKCR (``mkcr=False``): output = pre-denoised image."""
    stage = build_cgd(weights, variant="nrtc", **options)
    stage.name = "cgd-nrtc"
    return stage
