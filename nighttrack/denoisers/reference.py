"""Classical reference denoisers as stages: ``nlm`` (OpenCV colour non-local means) and ``bilateral``.

Each converts the RGB [0, 1] tensor to an H x W x 3 uint8 BGR image per batch item (rounding), runs
OpenCV, and converts back; the parameters are the fields of :class:`NLMOptions` /
:class:`BilateralOptions` (defaults there), options override them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import torch

from ..config import from_mapping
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


class OpenCVStage(Stage):
    """Applies an OpenCV function (uint8 BGR -> uint8 BGR) to each image of the batch."""

    def __init__(self, name: str, params: dict[str, Any], check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        self.name = name
        self.params = params

    def _denoise_bgr(self, bgr):  # pragma: no cover - overridden
        raise NotImplementedError

    def process(self, x: torch.Tensor) -> torch.Tensor:
        out = [bgr_to_tensor(self._denoise_bgr(tensor_to_bgr(img[None])))[0] for img in x]
        return torch.stack(out).to(device=x.device, dtype=x.dtype)

    def extra_repr(self) -> str:
        return f"name={self.name!r}, " + ", ".join(f"{k}={v}" for k, v in self.params.items())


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


def build_opencv(entry: Entry, weights: object = None, *, stage: str, **options: Any) -> OpenCVStage:
    """The builder of the ``nlm`` and ``bilateral`` rows: the row's options dataclass, its stage class."""
    if weights is not None:
        raise InputContractError(f"denoiser {entry.name} takes no weights, got {weights!r}")
    check = bool(options.pop("check_inputs", True))
    typed = from_mapping(entry.options_class(), options, f"denoiser {entry.name}", noun="option")
    return resolve(stage)(entry.name, dataclasses.asdict(typed), check_inputs=check)
