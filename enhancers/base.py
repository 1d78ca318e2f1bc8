"""The base class of the learned enhancer stages (their padding: :func:`nighttrack.stage.pad_to_multiple`).

Every enhancer is a :class:`nighttrack.stage.Stage`: N x 3 x H x W float **RGB in [0, 1]** in, same
shape and range out, for any H and W.
"""

from __future__ import annotations

import logging

import torch

from nighttrack.stage import Stage

log = logging.getLogger(__name__)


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
