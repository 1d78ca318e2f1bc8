"""Denoisers as stages (N x 3 x H x W RGB [0, 1] -> the same): CGDenoiser and reference denoisers.

Public API::

    from nighttrack.denoisers import build_denoiser, list_denoisers, DENOISERS
    stage = build_denoiser("cgd")                     # bundled small full model, deterministic
    stage = build_denoiser("cgd", weights="cgd/official", resolution="official")
    stage = build_denoiser("cgd-mkcr")                # ablation: MKCR only (nrtc=False)

Names: ``none``, ``cgd`` (= ``cgd-full``), ``cgd-mkcr``, ``cgd-nrtc``, ``nlm``, ``bilateral``,
``unsharp`` (a luma unsharp mask: a texture reference, not a denoiser), ``dncnn``, ``restormer``.
Listing names imports nothing heavy; building imports the family.
"""

from __future__ import annotations

import os
from typing import Any

from .family import DENOISERS, WEIGHTS


def build_denoiser(name: str, weights: str | os.PathLike | None = None, **options: Any):
    """Build the denoiser stage ``name`` (see :data:`DENOISERS`) with ``weights`` and options.

    Returns a :class:`nighttrack.stage.Stage`; learned ones expose ``.net`` with official keys.
    """
    return DENOISERS.build_with_entry(name, weights, **options)


def list_denoisers() -> list[str]:
    """Registered denoiser names, sorted."""
    return DENOISERS.names()


__all__ = ["DENOISERS", "WEIGHTS", "build_denoiser", "list_denoisers"]
