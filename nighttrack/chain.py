"""The preprocessing chain that a Siamese tracker applies to its template and search crops.

The tracker crops and resizes (average-colour padding, context 0.5) and hands the crop over as pysot does:
a 1 x 3 x S x S float tensor, **BGR, 0-255**. :class:`StageChain` converts once
(BGR 0-255 -> RGB [0, 1]), runs the stages, clamps, and converts back. The stage lists for the template
and the search crop are separate, because the official CGDenoiser SiamRPN++ pipeline orders them
differently (``official_order``: it denoises the template before enhancing it, but enhances the search
crop first); the default is the paper's order on both, enhance then denoise.

``channel_order="bgr"`` reproduces the official quirk of feeding BGR crops to networks trained on RGB.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
from torch import nn

from .errors import InputContractError
from .precision import Precision, autocast, check_precision

Kind = Literal["template", "search"]


class StageChain(nn.Module):
    """Stages applied to tracker crops.

    Args:
        template_stages: stages for the template crop, in order (e.g. ``[enhancer, denoiser]``).
        search_stages: stages for the search crop; ``None`` means the same modules as the template.
        channel_order: ``"rgb"`` (default, what the networks were trained on) or ``"bgr"``
            (official quirk: the crop's BGR channels are fed as they are).
        precision: ``"auto"`` (default: bf16 on CPUs with native bf16 units and on CUDA, else fp32),
            ``"fp32"``, ``"bf16"`` or ``"fp16"`` (autocast on the crop's device; see
            :mod:`nighttrack.precision`). ``auto`` is resolved when the chain runs, on the crop's device.
    """

    def __init__(
        self,
        template_stages: Sequence[nn.Module] = (),
        search_stages: Sequence[nn.Module] | None = None,
        channel_order: Literal["rgb", "bgr"] = "rgb",
        precision: Precision = "auto",
    ):
        super().__init__()
        if channel_order not in ("rgb", "bgr"):
            raise InputContractError(f"channel_order: expected 'rgb' or 'bgr', got {channel_order!r}")
        check_precision(precision)
        self.template_stages = nn.ModuleList(template_stages)
        self.search_stages = self.template_stages if search_stages is None else nn.ModuleList(search_stages)
        self.channel_order = channel_order
        self.precision = precision

    @property
    def empty(self) -> bool:
        """True when no stage would run (the tracker can skip the conversions)."""
        return len(self.template_stages) == 0 and len(self.search_stages) == 0

    def names(self, kind: Kind = "search") -> list[str]:
        """Stage names in order, for run names and manifests."""
        stages = self.search_stages if kind == "search" else self.template_stages
        return [getattr(s, "name", type(s).__name__) for s in stages]

    def _autocast(self, device: torch.device):
        # fp16 on the CPU was always accepted here (torch autocasts it); only the trainers refuse it.
        return autocast(device, self.precision, cpu_fp16=True)

    @torch.inference_mode()
    def forward(self, crop: torch.Tensor, kind: Kind = "search") -> torch.Tensor:
        """Run the chain on a crop.

        Args:
            crop: 1 x 3 x S x S (or N x 3 x H x W) float tensor, BGR, values 0-255 (pysot's crop).
            kind: ``"template"`` (once, at ``init``) or ``"search"`` (every frame).

        Returns:
            The processed crop, same shape, BGR 0-255, float32.
        """
        stages = self.template_stages if kind == "template" else self.search_stages
        if len(stages) == 0:
            return crop
        x = crop.float() / 255.0
        if self.channel_order == "rgb":
            x = x.flip(1)  # BGR -> RGB
        x = x.clamp_(0.0, 1.0)
        with self._autocast(x.device):
            for stage in stages:
                x = stage(x)
        x = x.float().clamp_(0.0, 1.0)
        if self.channel_order == "rgb":
            x = x.flip(1)  # RGB -> BGR
        return x * 255.0

    @torch.inference_mode()
    def intermediates(self, crop: torch.Tensor, kind: Kind = "search") -> list[tuple[str, torch.Tensor]]:
        """Every stage's output on ``crop``, as :meth:`forward` computes them (for display).

        Args:
            crop: 1 x 3 x S x S float tensor, BGR, 0-255.
            kind: ``"template"`` or ``"search"``: which stage list.

        Returns:
            ``[(stage name, output)]`` in order; each output 1 x 3 x S x S float32, BGR, 0-255, clamped.
        """
        stages = self.template_stages if kind == "template" else self.search_stages
        x = (crop.float() / 255.0).to(next(iter(self.parameters()), crop).device)
        if self.channel_order == "rgb":
            x = x.flip(1)
        x = x.clamp_(0.0, 1.0)
        out = []
        with self._autocast(x.device):
            for name, stage in zip(self.names(kind), stages):
                x = stage(x)
                y = x.float().clamp(0.0, 1.0)
                out.append((name, (y.flip(1) if self.channel_order == "rgb" else y) * 255.0))
        return out
