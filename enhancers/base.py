"""Shared pieces of the learned enhancer stages: padding to a multiple, the curve stage base class.

Every enhancer is a :class:`nighttrack.stage.Stage`: N x 3 x H x W float **RGB in [0, 1]** in, same
shape and range out, for any H and W.
"""

from __future__ import annotations

import logging

import torch
import torch.nn.functional as F

from nighttrack.errors import InputContractError
from nighttrack.stage import Stage

log = logging.getLogger(__name__)

PAD_MODES = ("reflect", "replicate")


def pad_to_multiple(x: torch.Tensor, multiple: int, mode: str = "reflect") -> tuple[torch.Tensor, int, int]:
    """Pad the bottom and right of ``x`` (N x C x H x W) so that H and W are multiples of ``multiple``.

    Nothing is padded on a side that is already a multiple (the CGDenoiser wrapper's rule). Reflect
    padding needs a pad smaller than the side; when it is not, replicate padding is used for that call
    (the official wrapper would fail there).

    Returns:
        The padded tensor and the original H and W (to crop back with ``out[..., :h, :w]``).
    """
    if multiple < 1:
        raise InputContractError(f"pad multiple: expected an integer >= 1, got {multiple}")
    if mode not in PAD_MODES:
        raise InputContractError(f"pad_mode: expected one of {', '.join(PAD_MODES)}, got {mode!r}")
    h, w = x.shape[-2:]
    ph, pw = (-h) % multiple, (-w) % multiple
    if ph == 0 and pw == 0:
        return x, h, w
    if mode == "reflect" and (ph >= h or pw >= w):
        mode = "replicate"
    return F.pad(x, (0, pw, 0, ph), mode=mode), h, w


class LearnedEnhancer(Stage):
    """Base of the learned stages: holds ``.net`` (official keys) and runs it without gradients.

    Attributes:
        net: the official network (its ``forward`` returns the official tuple, enhanced image first).
        clamp: clamp the stage output to [0, 1] (the official networks do not clamp).
    """

    def __init__(self, net: torch.nn.Module, clamp: bool = True, check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        self.net = net
        self.clamp = clamp

    def to_net(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` in the dtype of the network's parameters (float64 input to a float32 net, say)."""
        dtype = next(self.net.parameters()).dtype
        return x if x.dtype == dtype or torch.is_autocast_enabled(x.device.type) else x.to(dtype)

    def finish(self, out: torch.Tensor) -> torch.Tensor:
        """Clamp to [0, 1] when ``clamp`` is set."""
        return out.clamp(0.0, 1.0) if self.clamp else out
