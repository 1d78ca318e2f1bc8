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
from typing import TYPE_CHECKING, Any

from .family import DEFAULT_WEIGHTS, ENHANCERS, WEIGHTS

if TYPE_CHECKING:  # listing names imports no torch
    from nighttrack.stage import Stage


def build_enhancer(name: str, weights: str | os.PathLike | None = None, **options: Any) -> Stage:
    """Build the enhancer stage ``name`` (``none``, ``dce``, ``sct``, ``darklighter``, ``gamma``, ``clahe``).

    Args:
        name: registered name (case-insensitive; ``dce++`` is an alias of ``dce``).
        weights: a checkpoint path or a registered name (see ``WEIGHTS``); ``None`` uses the default
            (bundled ``dce/night`` for ``dce``, random initialisation for ``sct``/``darklighter``);
            ``"random"`` forces a random initialisation.
        **options: fields of the stage's options dataclass, whose defaults are the stage's (e.g.
            ``scale_factor=1`` for ``dce``, ``official=True`` for ``sct``, ``mode="fixed", gamma=0.4``
            for ``gamma``), plus ``check_inputs`` (default True).

    Returns:
        The stage in eval mode, mapping N x 3 x H x W RGB [0, 1] to the same.

    Raises:
        UnknownNameError: unknown enhancer name (the message lists the valid ones).
        ConfigError: unknown option or wrong type.
        MissingWeightsError / CheckpointMismatchError: weights not found or not matching.
    """
    return ENHANCERS.build_with_entry(name, weights, **options)


def list_enhancers() -> list[str]:
    """Registered enhancer names, sorted."""
    return ENHANCERS.names()


__all__ = ["DEFAULT_WEIGHTS", "ENHANCERS", "WEIGHTS", "build_enhancer", "list_enhancers"]
