"""Classical enhancers: gamma (fixed or adaptive to the crop's mean) and CLAHE, as functions and stages.

Each operation is a pure function on N x 3 x H x W float RGB tensors in [0, 1] plus a thin
:class:`~nighttrack.stage.Stage` module that calls it with its options (kornia's function/module pair).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from nighttrack.config import in_range
from nighttrack.errors import InputContractError
from nighttrack.stage import Stage

GAMMA_MODES = ("adaptive", "fixed")
#: Scale of the L channel of float Lab (0-100) to the 8 bits of OpenCV's CLAHE (its clip limit is
#: defined on a 256-bin histogram; a 16-bit histogram would make it a plain equalisation).
L_TO_U8 = 255.0 / 100.0


def gamma_correct(x: torch.Tensor, gamma: float | torch.Tensor) -> torch.Tensor:
    """``x ** gamma`` (gamma < 1 brightens). ``gamma``: a number, or an N-vector (one per image)."""
    g = torch.as_tensor(gamma, dtype=x.dtype, device=x.device)
    if g.ndim == 1:
        g = g.view(-1, 1, 1, 1)
    if bool((g <= 0).any()):
        raise InputContractError(f"gamma: expected > 0, got {gamma}")
    return x.clamp(0.0, 1.0).pow(g)


def adaptive_gamma_values(
    x: torch.Tensor, target: float = 0.45, min_gamma: float = 0.2, max_gamma: float = 1.0, eps: float = 1e-4
) -> torch.Tensor:
    """Per image, the gamma that maps the mean grey level to ``target``, clipped to [min, max].

    gamma = log(target) / log(mean); a mean below ``eps`` uses ``min_gamma``. Returns an N-vector.
    """
    if not 0.0 < target < 1.0:
        raise InputContractError(f"gamma target: expected a level in (0, 1), got {target}")
    mean = x.mean(dim=(1, 2, 3)).clamp(eps, 1.0 - eps)
    g = torch.log(torch.as_tensor(target, dtype=x.dtype, device=x.device)) / torch.log(mean)
    return g.clamp(min_gamma, max_gamma)


def adaptive_gamma(
    x: torch.Tensor, target: float = 0.45, min_gamma: float = 0.2, max_gamma: float = 1.0
) -> torch.Tensor:
    """Gamma correction with each image's own :func:`adaptive_gamma_values`."""
    return gamma_correct(x, adaptive_gamma_values(x, target, min_gamma, max_gamma))


def clahe_rgb_uint8(image: np.ndarray, clip_limit: float = 2.0, tiles: int = 8) -> np.ndarray:
    """CLAHE on the lightness of an H x W x 3 uint8 **RGB** image (OpenCV, 8-bit Lab); returns uint8 RGB."""
    import cv2

    lab = cv2.cvtColor(image, cv2.COLOR_RGB2LAB)
    clahe = cv2.createCLAHE(clipLimit=float(clip_limit), tileGridSize=(int(tiles), int(tiles)))
    lab[:, :, 0] = clahe.apply(np.ascontiguousarray(lab[:, :, 0]))
    return cv2.cvtColor(lab, cv2.COLOR_LAB2RGB)


def clahe(x: torch.Tensor, clip_limit: float = 2.0, tiles: int = 8) -> torch.Tensor:
    """CLAHE (OpenCV) on the L channel of float Lab, image by image (a and b keep float precision).

    Args:
        x: N x 3 x H x W float RGB in [0, 1].
        clip_limit: OpenCV contrast limit (> 0).
        tiles: tiles per side of the CLAHE grid (>= 1).

    Returns:
        Same shape, dtype and device, RGB in [0, 1].
    """
    import cv2

    if clip_limit <= 0 or int(tiles) < 1:
        raise InputContractError(f"clahe: expected clip_limit > 0 and tiles >= 1, got {clip_limit}, {tiles}")
    op = cv2.createCLAHE(clipLimit=float(clip_limit), tileGridSize=(int(tiles), int(tiles)))
    arr = x.detach().float().clamp(0, 1).permute(0, 2, 3, 1).cpu().numpy()
    out = np.empty_like(arr)
    for i, img in enumerate(arr):
        lab = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2Lab)
        light = np.clip(lab[:, :, 0] * L_TO_U8 + 0.5, 0, 255).astype(np.uint8)
        lab[:, :, 0] = op.apply(light).astype(np.float32) / L_TO_U8
        out[i] = np.clip(cv2.cvtColor(lab, cv2.COLOR_Lab2RGB), 0.0, 1.0)
    return torch.from_numpy(out).permute(0, 3, 1, 2).to(device=x.device, dtype=x.dtype)


@dataclass(frozen=True)
class GammaOptions:
    """Options of the ``gamma`` stage.

    Attributes:
        mode: ``adaptive`` (per crop, from its mean) or ``fixed``.
        gamma: the exponent in ``fixed`` mode (> 0; < 1 brightens).
        target: mean grey level the adaptive mode aims at, in (0, 1).
        min_gamma, max_gamma: bounds of the adaptive exponent (> 0; 1 = never darken).
    """

    mode: str = "adaptive"
    gamma: float = field(default=0.5, metadata=in_range(0, None, open_lo=True))
    target: float = field(default=0.45, metadata=in_range(0, 1, open_lo=True, open_hi=True))
    min_gamma: float = field(default=0.2, metadata=in_range(0, None, open_lo=True))
    max_gamma: float = field(default=1.0, metadata=in_range(0, None, open_lo=True))


class GammaEnhancer(Stage):
    """The ``gamma`` stage (calls :func:`gamma_correct` or :func:`adaptive_gamma`)."""

    name = "gamma"

    def __init__(self, options: GammaOptions | None = None, check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        options = options or GammaOptions()
        if options.mode not in GAMMA_MODES:
            raise InputContractError(
                f"gamma mode: expected one of {', '.join(GAMMA_MODES)}, got {options.mode!r}"
            )
        if options.gamma <= 0 or not 0 < options.min_gamma <= options.max_gamma:
            raise InputContractError(
                f"gamma: expected gamma > 0 and 0 < min_gamma <= max_gamma, got {options}"
            )
        self.options = options

    def process(self, x: torch.Tensor) -> torch.Tensor:
        o = self.options
        if o.mode == "fixed":
            return gamma_correct(x, o.gamma)
        return adaptive_gamma(x, o.target, o.min_gamma, o.max_gamma)


@dataclass(frozen=True)
class ClaheOptions:
    """Options of the ``clahe`` stage: OpenCV ``clipLimit`` (> 0) and tiles per side of the grid."""

    clip_limit: float = field(default=2.0, metadata=in_range(0, None, open_lo=True))
    tiles: int = 8


class ClaheEnhancer(Stage):
    """The ``clahe`` stage (calls :func:`clahe`)."""

    name = "clahe"

    def __init__(self, options: ClaheOptions | None = None, check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        self.options = options or ClaheOptions()
        if self.options.clip_limit <= 0 or self.options.tiles < 1:
            raise InputContractError(f"clahe: expected clip_limit > 0 and tiles >= 1, got {self.options}")

    def process(self, x: torch.Tensor) -> torch.Tensor:
        return clahe(x, self.options.clip_limit, self.options.tiles)
