"""Classical reference stages for the denoiser slot: ``nlm``, ``bilateral`` and ``unsharp``.

``nlm`` (OpenCV colour non-local means) and ``bilateral`` convert the RGB [0, 1] tensor to an H x W x 3
uint8 BGR image per batch item (rounding), run OpenCV, and convert back; the parameters are the fields of
:class:`NLMOptions` / :class:`BilateralOptions` (defaults there), options override them.

``unsharp`` is not a denoiser: an unsharp mask of luma (:func:`unsharp_luma`, in torch, on the float
tensor), the reference for *restoring* the texture a camera's noise reduction took, which is most of what
a perfect denoiser gives the tracker on calibrated SynthDark (docs/results.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import torch

from ..config import from_mapping, in_range
from ..errors import InputContractError
from ..registry import Entry, resolve
from ..stage import Stage, bgr_to_tensor, tensor_to_bgr


@dataclass(frozen=True)
class NLMOptions:
    """``cv2.fastNlMeansDenoisingColored`` parameters.

    Attributes:
        h, h_color: filter strength for luminance and colour.
        template_window, search_window: window sizes in pixels (odd).
    """

    h: float = 10.0
    h_color: float = 10.0
    template_window: int = 7
    search_window: int = 21


@dataclass(frozen=True)
class BilateralOptions:
    """``cv2.bilateralFilter`` parameters.

    Attributes:
        diameter: neighbourhood diameter (pixels).
        sigma_color: colour sigma (0-255 levels).
        sigma_space: space sigma (pixels).
    """

    diameter: int = 7
    sigma_color: float = 40.0
    sigma_space: float = 5.0


@dataclass(frozen=True)
class UnsharpOptions:
    """Unsharp mask of luma (:func:`unsharp_luma`).

    Attributes:
        amount: gain of the detail added back (0 = identity; the SynthDark cameras use 0.3-0.7).
        sigma: Gaussian sigma of the blur that defines the detail, in pixels (> 0).
    """

    amount: float = 0.5
    sigma: float = field(default=1.0, metadata=in_range(0, None, open_lo=True))


#: Rec. 601 luma weights of R, G, B (what OpenCV's YCrCb uses).
_LUMA = (0.299, 0.587, 0.114)


def _blur_radius(sigma: float) -> int:
    """The Gaussian's radius in pixels, ``round(3 sigma)``; a one-line error unless ``sigma > 0``."""
    if not sigma > 0:
        raise InputContractError(f"denoiser unsharp: sigma: expected > 0 pixels, got {sigma}")
    return int(3 * sigma + 0.5)


def unsharp_luma(x: torch.Tensor, amount: float, sigma: float) -> torch.Tensor:
    """Sharpen the luma of ``x`` (N x 3 x H x W, RGB in [0, 1]): ``x + amount (Y - G_sigma * Y)``, clamped.

    The same detail is added to R, G and B, so the chroma (Cr, Cb) is unchanged and only luma is
    sharpened. The Gaussian (kornia's) has radius ``round(3 sigma)`` and replicates the border.
    Returns the same shape and dtype.
    """
    import kornia

    side = 2 * _blur_radius(sigma) + 1
    y = _LUMA[0] * x[:, 0:1] + _LUMA[1] * x[:, 1:2] + _LUMA[2] * x[:, 2:3]
    blur = kornia.filters.gaussian_blur2d(y, (side, side), (sigma, sigma), border_type="replicate")
    return (x + amount * (y - blur)).clamp(0, 1)


class ParamStage(Stage):
    """A stage without weights, set by a row's options (``params``: the options dataclass as a dict)."""

    def __init__(self, name: str, params: dict[str, Any], check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        self.name = name
        self.params = params

    def extra_repr(self) -> str:
        return f"name={self.name!r}, " + ", ".join(f"{k}={v}" for k, v in self.params.items())


class UnsharpStage(ParamStage):
    """:func:`unsharp_luma` as a stage (float in, float out, no uint8 rounding)."""

    def __init__(self, name: str, params: dict[str, Any], check_inputs: bool = True):
        super().__init__(name, params, check_inputs=check_inputs)
        _blur_radius(float(params["sigma"]))  # a bad sigma fails when the stage is built

    def process(self, x: torch.Tensor) -> torch.Tensor:
        return unsharp_luma(x, float(self.params["amount"]), float(self.params["sigma"]))


class OpenCVStage(ParamStage):
    """Applies an OpenCV function (uint8 BGR -> uint8 BGR) to each image of the batch."""

    def _denoise_bgr(self, bgr):  # pragma: no cover - overridden
        raise NotImplementedError

    def process(self, x: torch.Tensor) -> torch.Tensor:
        out = [bgr_to_tensor(self._denoise_bgr(tensor_to_bgr(img[None])))[0] for img in x]
        return torch.stack(out).to(device=x.device, dtype=x.dtype)


class NLMStage(OpenCVStage):
    """``cv2.fastNlMeansDenoisingColored`` (h, h_color, template_window, search_window)."""

    def _denoise_bgr(self, bgr):
        import cv2

        p = self.params
        return cv2.fastNlMeansDenoisingColored(
            bgr, None, float(p["h"]), float(p["h_color"]), int(p["template_window"]), int(p["search_window"])
        )


class BilateralStage(OpenCVStage):
    """``cv2.bilateralFilter`` (diameter, sigma_color, sigma_space)."""

    def _denoise_bgr(self, bgr):
        import cv2

        p = self.params
        return cv2.bilateralFilter(bgr, int(p["diameter"]), float(p["sigma_color"]), float(p["sigma_space"]))


def build_opencv(entry: Entry, weights: object = None, *, stage: str, **options: Any) -> Stage:
    """The builder of the ``nlm``, ``bilateral`` and ``unsharp`` rows: the row's options, its stage class."""
    if weights is not None:
        raise InputContractError(f"denoiser {entry.name} takes no weights, got {weights!r}")
    check = bool(options.pop("check_inputs", True))
    typed = from_mapping(entry.options_class(), options, f"denoiser {entry.name}", noun="option")
    return resolve(stage)(entry.name, dataclasses.asdict(typed), check_inputs=check)
