"""Low-light enhancers, the first stage of the chain: DCE++, SCT, DarkLighter, gamma, CLAHE, none.

Every enhancer is a :class:`nighttrack.stage.Stage`: N x 3 x H x W float RGB in [0, 1] in, same out,
any H and W. Learned ones expose the official network as ``.net`` (official state_dict keys).

Example:
    >>> from nighttrack.enhancers import build_enhancer
    >>> stage = build_enhancer("dce")            # bundled nighttrack weights, scale factor 12
    >>> stage = build_enhancer("dce", weights="dce/official", scale_factor=1)
"""

from __future__ import annotations

import os
from typing import Any

from nighttrack.registry import Registry
from nighttrack.stage import Stage

from .weights import DEFAULT_WEIGHTS, WEIGHTS

ENHANCERS = Registry("enhancer")
ENHANCERS.add("none", "nighttrack.enhancers.builders:build_none", help="no enhancement")
ENHANCERS.add(
    "dce",
    "nighttrack.enhancers.builders:build_dce",
    help="Zero-DCE++ (bundled weights)",
    aliases=("dce++", "zerodce++"),
)
ENHANCERS.add("sct", "nighttrack.enhancers.builders:build_sct", help="SCT, spatial-channel Transformer U-Net")
ENHANCERS.add("darklighter", "nighttrack.enhancers.builders:build_darklighter", help="DarkLighter (ME-Net)")
ENHANCERS.add(
    "gamma", "nighttrack.enhancers.builders:build_gamma", help="gamma, fixed or adaptive to the crop"
)
ENHANCERS.add(
    "clahe", "nighttrack.enhancers.builders:build_clahe", help="CLAHE on the Lab lightness (OpenCV)"
)


def build_enhancer(name: str, weights: str | os.PathLike | None = None, **options: Any) -> Stage:
    """Build the enhancer stage ``name`` (``none``, ``dce``, ``sct``, ``darklighter``, ``gamma``, ``clahe``).

    Args:
        name: registered name (case-insensitive; ``dce++`` is an alias of ``dce``).
        weights: a checkpoint path or a registered name (see ``WEIGHTS``); ``None`` uses the default
            (bundled ``dce/night`` for ``dce``, random initialisation for ``sct``/``darklighter``);
            ``"random"`` forces a random initialisation.
        **options: stage options overriding presets/stages.yaml (e.g. ``scale_factor=1`` for ``dce``,
            ``official=True`` for ``sct``, ``mode="fixed", gamma=0.4`` for ``gamma``), plus
            ``check_inputs`` (default True).

    Returns:
        The stage in eval mode, mapping N x 3 x H x W RGB [0, 1] to the same.

    Raises:
        UnknownNameError: unknown enhancer name (the message lists the valid ones).
        ConfigError: unknown option or wrong type.
        MissingWeightsError / CheckpointMismatchError: weights not found or not matching.
    """
    return ENHANCERS.build(name, weights, **options)


def list_enhancers() -> list[str]:
    """Registered enhancer names, sorted."""
    return ENHANCERS.names()


__all__ = ["DEFAULT_WEIGHTS", "ENHANCERS", "WEIGHTS", "build_enhancer", "list_enhancers"]
