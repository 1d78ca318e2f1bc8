"""Classical reference denoisers as stages: ``nlm`` (OpenCV colour non-local means) and ``bilateral``.

Each converts the RGB [0, 1] tensor to an H x W x 3 uint8 BGR image per batch item (rounding), runs
OpenCV, and converts back; parameters come from ``presets/reference.yaml``, options override them.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from typing import Any

import torch
import yaml

from ..errors import ConfigError, InputContractError
from ..stage import Stage, bgr_to_tensor, tensor_to_bgr


@lru_cache(maxsize=1)
def _presets() -> dict[str, dict[str, Any]]:
    return yaml.safe_load(
        resources.files("nighttrack.denoisers").joinpath("presets/reference.yaml").read_text()
    )


def _params(name: str, options: dict[str, Any]) -> dict[str, Any]:
    params = dict(_presets()[name])
    unknown = sorted(set(options) - set(params) - {"check_inputs"})
    if unknown:
        raise ConfigError(f"denoiser {name}: unknown option(s) {unknown}; valid: {sorted(params)}")
    params.update({k: v for k, v in options.items() if k in params})
    return params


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


def _no_weights(name: str, weights: object) -> None:
    if weights is not None:
        raise InputContractError(f"denoiser {name} takes no weights, got {weights!r}")


def build_nlm(weights: object = None, **options: Any) -> NLMStage:
    """The ``nlm`` stage; options: h, h_color, template_window, search_window."""
    _no_weights("nlm", weights)
    params = _params("nlm", options)
    return NLMStage("nlm", params, check_inputs=options.get("check_inputs", True))


def build_bilateral(weights: object = None, **options: Any) -> BilateralStage:
    """The ``bilateral`` stage; options: diameter, sigma_color, sigma_space."""
    _no_weights("bilateral", weights)
    params = _params("bilateral", options)
    return BilateralStage("bilateral", params, check_inputs=options.get("check_inputs", True))
