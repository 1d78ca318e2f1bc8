"""The chain's modes as data, and their one check: stage order, channel order, crops to denoise.

The run (:class:`~nighttrack.pipeline.RunSpec`), the chain (:mod:`nighttrack.chain`) and the command line
(``--order``, ``--channel-order``, ``--denoise-crops``) all read the values here, so that a mode is named
and checked in one place. Imports nothing heavy (the command line builds its choices from it).

* :data:`ORDERS`: a run's stage order, ``paper`` (enhance then denoise) or ``official`` (the official
  pipelines' orders, per tracker: its family table's ``official_order``).
* :data:`STAGE_ORDERS`: the orders :func:`nighttrack.chain.build_chain` builds (``official`` maps to one
  of the two ``cgdenoiser-*`` orders).
* :data:`CHANNEL_ORDERS`: ``rgb`` (the networks' training order) or ``bgr`` (the official quirk).
* :data:`DENOISE_CROPS`: which crops the denoiser runs on.
"""

from __future__ import annotations

from collections.abc import Iterable

from .errors import InputContractError

#: A run's stage order (``RunSpec.order``, ``--order``).
ORDERS = ("paper", "official")
#: The stage orders :func:`nighttrack.chain.build_chain` knows (see :mod:`nighttrack.chain`).
STAGE_ORDERS = ("paper", "cgdenoiser-siamrpn", "cgdenoiser-other")
#: The channel order the stages see (``rgb``: what the networks were trained on; ``bgr``: the quirk).
CHANNEL_ORDERS = ("rgb", "bgr")
#: Which crops the denoiser runs on (``both``: the paper's chain).
DENOISE_CROPS = ("both", "search", "template")


def check_mode(option: str, value: str, allowed: Iterable[str]) -> str:
    """``value`` when it is one of ``allowed``.

    Raises:
        InputContractError: another value (one line naming ``option`` and the allowed values).
    """
    allowed = tuple(allowed)
    if value not in allowed:
        raise InputContractError(f"{option}: expected one of {', '.join(allowed)}, got {value!r}")
    return value


__all__ = ["CHANNEL_ORDERS", "DENOISE_CROPS", "ORDERS", "STAGE_ORDERS", "check_mode"]
