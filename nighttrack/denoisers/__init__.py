"""Denoisers as stages (N x 3 x H x W RGB [0, 1] -> the same): CGDenoiser and reference denoisers.

Public API::

    from nighttrack.denoisers import build_denoiser, list_denoisers, DENOISERS
    stage = build_denoiser("cgd")                     # bundled small full model, deterministic
    stage = build_denoiser("cgd", weights="cgd/official", resolution="official")
    stage = build_denoiser("cgd-mkcr")                # ablation: MKCR only (nrtc=False)

Names: ``none``, ``cgd`` (= ``cgd-full``), ``cgd-mkcr``, ``cgd-nrtc``, ``nlm``, ``bilateral``,
``dncnn``, ``restormer``. Listing names imports nothing heavy; building imports the family.
"""

from __future__ import annotations

import os
from typing import Any

from ..registry import Registry

DENOISERS = Registry("denoiser")
DENOISERS.add("none", "nighttrack.stage:build_identity", help="no denoising (baseline)")
DENOISERS.add(
    "cgd", "nighttrack.denoisers.build:build_cgd", help="CGDenoiser, full model", aliases=("cgd-full",)
)
DENOISERS.add(
    "cgd-mkcr", "nighttrack.denoisers.variants:build_cgd_mkcr", help="CGDenoiser ablation: MKCR only"
)
DENOISERS.add(
    "cgd-nrtc", "nighttrack.denoisers.variants:build_cgd_nrtc", help="CGDenoiser ablation: NRTC only"
)
DENOISERS.add("nlm", "nighttrack.denoisers.reference:build_nlm", help="OpenCV non-local means (colour)")
DENOISERS.add("bilateral", "nighttrack.denoisers.reference:build_bilateral", help="OpenCV bilateral filter")
DENOISERS.add("dncnn", "nighttrack.denoisers.dncnn:build_dncnn", help="DnCNN (17 layers, residual)")
DENOISERS.add(
    "restormer", "nighttrack.denoisers.restormer:build_restormer", help="Restormer, real-denoising size"
)


def build_denoiser(name: str, weights: str | os.PathLike | None = None, **options: Any):
    """Build the denoiser stage ``name`` (see :data:`DENOISERS`) with ``weights`` and options.

    Returns a :class:`nighttrack.stage.Stage`; learned ones expose ``.net`` with official keys.
    """
    return DENOISERS.build(name, weights=weights, **options)


def list_denoisers() -> list[str]:
    """Registered denoiser names, sorted."""
    return DENOISERS.names()


__all__ = ["DENOISERS", "build_denoiser", "list_denoisers"]
