"""The stage contract shared by enhancers and denoisers.

A stage is an ``nn.Module`` mapping an N x 3 x H x W float tensor, **RGB in [0, 1]**, to the same shape
and range, for any H and W: each stage pads, resizes and crops internally as its network needs.
A learned stage exposes its network as ``.net`` (official state_dict keys and official forward).
"""

from __future__ import annotations

import torch
from torch import nn

from .checks import check_image_tensor


class Stage(nn.Module):
    """Base class: subclasses implement :meth:`process`; :meth:`forward` checks the contract around it.

    Attributes:
        name: registered name of the stage (``"dce"``, ``"cgd"``, ``"none"``, ...).
        check_inputs: validate shape, range and finiteness of every input (one reduction each).
    """

    name: str = "stage"

    def __init__(self, check_inputs: bool = True):
        super().__init__()
        self.check_inputs = check_inputs

    def process(self, x: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        """Map N x 3 x H x W RGB [0, 1] to the same shape and range."""
        raise NotImplementedError

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.check_inputs:
            check_image_tensor(x, f"{self.name} input")
        out = self.process(x)
        if out.shape != x.shape:  # a stage bug, not a user error
            raise RuntimeError(f"{self.name} changed the shape {tuple(x.shape)} -> {tuple(out.shape)}")
        return out

    def extra_repr(self) -> str:
        return f"name={self.name!r}"


class Identity(Stage):
    """The ``none`` stage: returns its input unchanged (the baseline without enhancer or denoiser)."""

    name = "none"

    def process(self, x: torch.Tensor) -> torch.Tensor:
        return x


def build_identity(entry: object = None, weights: object = None, **options: object) -> Identity:
    """Builder for the registered ``none`` stage (its table row first); ``weights`` must be ``None``."""
    from .errors import InputContractError

    if weights is not None:
        raise InputContractError("stage 'none' takes no weights")
    return Identity(**options)  # type: ignore[arg-type]
