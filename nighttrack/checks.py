"""Input checks at public boundaries; each failure raises InputContractError (expected vs got)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .errors import InputContractError, quote

if TYPE_CHECKING:  # torch is imported by the tensor check only: numpy tools use the frame check without it
    import torch


def check_image_tensor(x: torch.Tensor, name: str = "input", check_range: bool = True) -> None:
    """Check the stage contract: N x 3 x H x W floating tensor, finite, values in [0, 1].

    Range and finiteness checks cost one reduction each; they can be switched off per stage
    (``check_range=False``) on hot paths where the chain already guarantees them.
    """
    import torch

    if not isinstance(x, torch.Tensor):
        raise InputContractError(f"{name}: expected a torch.Tensor N x 3 x H x W, got {type(x).__name__}")
    if x.ndim != 4 or x.shape[1] != 3:
        raise InputContractError(f"{name}: expected shape N x 3 x H x W (RGB), got {tuple(x.shape)}")
    if not x.is_floating_point():
        raise InputContractError(
            f"{name}: expected a float tensor in [0, 1], got {x.dtype}; divide by 255 first"
        )
    if check_range:
        if not torch.isfinite(x).all():
            raise InputContractError(f"{name}: contains NaN or Inf values")
        lo, hi = float(x.min()), float(x.max())
        if lo < -1e-4 or hi > 1 + 1e-4:
            raise InputContractError(
                f"{name}: expected values in [0, 1], got [{lo:.4g}, {hi:.4g}]"
                + ("; it looks like 0-255 data: divide by 255" if hi > 2 else "")
            )


def check_frame(frame: np.ndarray, name: str = "frame") -> None:
    """Check a frame: H x W x 3 uint8 BGR array (the one frame check of nighttrack: trackers, stages,
    the chain's patches and the numpy tools use it; imports no torch)."""
    if not isinstance(frame, np.ndarray):
        raise InputContractError(
            f"{name}: expected an H x W x 3 uint8 BGR numpy array, got {type(frame).__name__}"
        )
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise InputContractError(
            f"{name}: expected H x W x 3 BGR, got shape {frame.shape}; "
            "convert grayscale or BGRA frames with nighttrack.io.to_bgr_uint8"
        )
    if frame.dtype != np.uint8:
        raise InputContractError(f"{name}: expected uint8 pixels, got {frame.dtype}")


def tracker_frame(frame: np.ndarray, first_shape: tuple[int, int] | None = None) -> np.ndarray:
    """A frame as every tracker takes it: grayscale, BGRA, 16-bit and float frames converted to
    H x W x 3 uint8 BGR (:func:`nighttrack.io.to_bgr_uint8`, logged), then checked (:func:`check_frame`);
    with ``first_shape`` (H, W of the sequence's first frame) a frame of another size is refused."""
    if isinstance(frame, np.ndarray) and (frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8):
        from .io import to_bgr_uint8

        frame = to_bgr_uint8(frame, "frame")
    check_frame(frame)
    if first_shape is not None and frame.shape[:2] != tuple(first_shape):
        raise InputContractError(
            f"frame: size {frame.shape[1]}x{frame.shape[0]} differs from the first frame's "
            f"{first_shape[1]}x{first_shape[0]}; call init() again for a new sequence"
        )
    return frame


def check_box(box: Sequence[float], frame_shape: Sequence[int] | None = None, name: str = "box") -> tuple:
    """Check an (x, y, w, h) box: four finite numbers, w > 0 and h > 0, overlapping the frame if given."""
    try:
        values = tuple(float(v) for v in box)
    except (TypeError, ValueError) as exc:
        raise InputContractError(f"{name}: expected four numbers (x, y, w, h), got {quote(box)}") from exc
    if len(values) != 4 or not all(np.isfinite(values)):
        raise InputContractError(f"{name}: expected four finite numbers (x, y, w, h), got {quote(box)}")
    x, y, w, h = values
    if w <= 0 or h <= 0:
        raise InputContractError(f"{name}: width and height must be > 0, got w={w:g}, h={h:g}")
    if frame_shape is not None:
        height, width = int(frame_shape[0]), int(frame_shape[1])
        if x >= width or y >= height or x + w <= 0 or y + h <= 0:
            raise InputContractError(
                f"{name}: ({x:g}, {y:g}, {w:g}, {h:g}) lies outside the {width}x{height} frame"
            )
    return values
