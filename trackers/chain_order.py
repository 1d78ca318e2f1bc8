"""Build the crop chain with the paper's stage order or an official pipeline's (trackers.md §4.3).

``stage_order``:

* ``paper`` (default): enhance then denoise, on template and search crops.
* ``cgdenoiser-siamrpn`` (official quirk, CGDenoiser ``siamrpn_pipeline.py``): the template is denoised
  then enhanced, the search crop enhanced then denoised.
* ``cgdenoiser-other`` (official, the other CGDenoiser pipelines): denoise then enhance on both.

``channel_order="bgr"`` reproduces the official channel quirk (BGR crops fed to RGB-trained stages).
"""

from __future__ import annotations

from typing import Literal

from torch import nn

from nighttrack.chain import StageChain
from nighttrack.errors import UnknownNameError
from nighttrack.precision import Precision

STAGE_ORDERS = ("paper", "cgdenoiser-siamrpn", "cgdenoiser-other")


def build_chain(
    enhancer: nn.Module | None = None,
    denoiser: nn.Module | None = None,
    stage_order: str = "paper",
    channel_order: Literal["rgb", "bgr"] = "rgb",
    precision: Precision = "auto",
) -> StageChain:
    """A :class:`StageChain` for the template and search crops from an enhancer and/or a denoiser.

    ``precision``: one of :data:`nighttrack.precision.PRECISIONS` (``auto`` resolved when the chain runs).
    """
    if stage_order not in STAGE_ORDERS:
        raise UnknownNameError("stage order", stage_order, STAGE_ORDERS)
    e = [enhancer] if enhancer is not None else []
    d = [denoiser] if denoiser is not None else []
    if stage_order == "paper":
        template, search = e + d, e + d
    elif stage_order == "cgdenoiser-siamrpn":
        template, search = d + e, e + d
    else:
        template, search = d + e, d + e
    return StageChain(template, search, channel_order=channel_order, precision=precision)
