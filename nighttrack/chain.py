"""The preprocessing chain that a Siamese tracker applies to its template and search crops.

The tracker crops and resizes (average-colour padding, context 0.5) and hands the crop over as pysot does:
a 1 x 3 x S x S float tensor, **BGR, 0-255**. :class:`StageChain` converts once
(BGR 0-255 -> RGB [0, 1]), runs the stages, clamps, and converts back. The stage lists for the template
and the search crop are separate, because the official CGDenoiser SiamRPN++ pipeline orders them
differently (``official_order``: it denoises the template before enhancing it, but enhances the search
crop first); the default is the paper's order on both, enhance then denoise.

``channel_order="bgr"`` reproduces the official quirk of feeding BGR crops to networks trained on RGB.

This module is the chain's one home: :func:`build_chain` orders an enhancer and a denoiser into a
:class:`StageChain` by one of :data:`STAGE_ORDERS` (trackers.md §4.3; the modes' values and their check
are in :mod:`nighttrack.modes`):

* ``paper`` (default): enhance then denoise, on template and search crops.
* ``cgdenoiser-siamrpn`` (official quirk, CGDenoiser ``siamrpn_pipeline.py``): the template is denoised
  then enhanced, the search crop enhanced then denoised.
* ``cgdenoiser-other`` (official, the other CGDenoiser pipelines): denoise then enhance on both.

Which official order a tracker uses is data in its family table (``official_order``), not code here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import torch
from torch import nn

from .checks import check_frame
from .modes import CHANNEL_ORDERS, DENOISE_CROPS, STAGE_ORDERS, check_mode
from .precision import Precision, autocast, check_precision
from .stage import Stage

Kind = Literal["template", "search"]


def patch_planes(patch: np.ndarray, rgb: bool = False, device: torch.device | str = "cpu") -> torch.Tensor:
    """An H x W x 3 uint8 BGR patch as a 1 x 3 x H x W uint8 tensor on ``device`` (RGB planes if ``rgb``).

    One uint8 copy (numpy's plane transpose, several times faster than a float32 reorder in torch); on
    CUDA the uint8 planes travel, a quarter of the bytes of float32.

    Raises:
        InputContractError: not an H x W x 3 uint8 numpy array.
    """
    check_frame(patch, "patch")
    planes = patch.transpose(2, 0, 1)
    src = torch.from_numpy(np.ascontiguousarray(planes[::-1] if rgb else planes))[None]
    device = torch.device(device)
    return src if src.device == device else src.to(device)


def run_stage(stage: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """One stage as the chain calls it: a :class:`Stage` with the default ``forward`` through
    ``forward_trusted`` (the chain's input is u / 255 and each stage's output is in [0, 1], so the range
    check is not repeated), any other module directly. ``x``: N x 3 x H x W, [0, 1]."""
    trusted = isinstance(stage, Stage) and type(stage).forward is Stage.forward
    return stage.forward_trusted(x) if trusted else stage(x)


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
        check_mode("channel_order", channel_order, CHANNEL_ORDERS)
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
        return self._run(stages, self._to_stages(crop))

    @torch.inference_mode()
    def run_patch(
        self,
        patch: np.ndarray,
        kind: Kind = "search",
        device: torch.device | str = "cpu",
        memory_format: torch.memory_format = torch.contiguous_format,
    ) -> torch.Tensor:
        """Run the chain on a tracker's uint8 patch, as :meth:`forward` on its float tensor would.

        The tracker's per-frame path, with one copy in and one out: the H x W x 3 uint8 BGR patch is
        rearranged into RGB planes in uint8 (numpy, a quarter of the bytes of float32), converted to
        float32 and divided by 255 in place (the same values as ``forward(patch as a float tensor)``;
        no clamp needed: u / 255 is in [0, 1]); the output is clamped into BGR planes of a new tensor and
        scaled in place. On CUDA the uint8 planes are moved, then converted there.

        Args:
            patch: H x W x 3 uint8 BGR numpy array (any strides).
            kind: ``"template"`` or ``"search"``.
            device: where the stages run (the chain's device).
            memory_format: of the returned tensor (``torch.channels_last`` for a channels-last tracker).

        Returns:
            1 x 3 x H x W float32 BGR 0-255 on ``device`` (the plain conversion when no stage runs).
        """
        stages = self.template_stages if kind == "template" else self.search_stages
        src = patch_planes(patch, rgb=len(stages) > 0 and self.channel_order == "rgb", device=device)
        if len(stages) == 0:  # the tracker's own conversion: BGR 0-255 float32
            return src.float().contiguous(memory_format=memory_format)
        y = self._run(stages, src.float().div_(255.0))
        return y.contiguous(memory_format=memory_format)

    @torch.inference_mode()
    def run_image(
        self, image: np.ndarray, kind: Kind = "search", device: torch.device | str = "cpu"
    ) -> np.ndarray:
        """:meth:`run_patch` on an H x W x 3 uint8 BGR image (any size), back to H x W x 3 uint8 BGR
        (rounded): what a frame-level tracker (one that reads whole frames) is given."""
        y = self.run_patch(image, kind, device)[0]
        return np.ascontiguousarray(y.add_(0.5).clamp_(0, 255).to(torch.uint8).permute(1, 2, 0).cpu().numpy())

    def _planes(self) -> tuple[int, int, int]:
        """Source plane of each output plane: BGR <-> RGB for ``rgb``, as they are for ``bgr``."""
        return (2, 1, 0) if self.channel_order == "rgb" else (0, 1, 2)

    def _to_stages(self, crop: torch.Tensor) -> torch.Tensor:
        """A BGR 0-255 crop as the stages' input (RGB for ``rgb``, [0, 1]) in one copy: plane by plane into
        a new float32 tensor (a plane copy is several times faster than torch.flip), then in place. The
        caller's crop is never written to."""
        x = torch.empty(crop.shape, dtype=torch.float32, device=crop.device)
        for c, s in enumerate(self._planes()):
            x[:, c].copy_(crop[:, s])
        return x.div_(255.0).clamp_(0.0, 1.0)

    def _to_bgr(self, x: torch.Tensor) -> torch.Tensor:
        """A stage output (RGB for ``rgb``, [0, 1]) back to BGR 0-255 float32 in one copy: each plane
        clamped into its place in a new NCHW tensor, then scaled in place."""
        x = x.float()
        out = torch.empty(x.shape, dtype=torch.float32, device=x.device)
        for c, s in enumerate(self._planes()):
            torch.clamp(x[:, s], 0.0, 1.0, out=out[:, c])
        return out.mul_(255.0)

    def _run(self, stages: nn.ModuleList, x: torch.Tensor) -> torch.Tensor:
        """The stages on ``x`` (RGB [0, 1]), back to BGR 0-255 float32."""
        with autocast(x.device, self.precision):
            for stage in stages:
                x = run_stage(stage, x)
        return self._to_bgr(x)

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
        x = self._to_stages(crop.to(next(iter(self.parameters()), crop).device))
        out = []
        with autocast(x.device, self.precision):
            for name, stage in zip(self.names(kind), stages):
                x = stage(x)
                out.append((name, self._to_bgr(x)))
        return out


def build_chain(
    enhancer: nn.Module | None = None,
    denoiser: nn.Module | None = None,
    stage_order: str = "paper",
    channel_order: Literal["rgb", "bgr"] = "rgb",
    precision: Precision = "auto",
    denoise_crops: str = "both",
) -> StageChain:
    """A :class:`StageChain` for the template and search crops from an enhancer and/or a denoiser.

    Args:
        enhancer, denoiser: the stages (``None``: not in the chain).
        stage_order: one of :data:`STAGE_ORDERS`.
        channel_order: ``rgb`` (default) or ``bgr`` (the official quirk).
        precision: one of :data:`nighttrack.precision.PRECISIONS` (``auto`` resolved when the chain runs).
        denoise_crops: ``both`` (default, the paper's chain), ``search`` (the denoiser on the search
            crops only; the template is only enhanced) or ``template`` (on the template only); the
            enhancer runs on both crops in every case.

    Raises:
        InputContractError: an unknown ``stage_order`` or ``denoise_crops`` (the message lists the valid
            ones; :func:`nighttrack.modes.check_mode`).
    """
    check_mode("stage_order", stage_order, STAGE_ORDERS)
    check_mode("denoise_crops", denoise_crops, DENOISE_CROPS)
    e = [enhancer] if enhancer is not None else []
    d = [denoiser] if denoiser is not None else []
    if stage_order == "paper":
        template, search = e + d, e + d
    elif stage_order == "cgdenoiser-siamrpn":
        template, search = d + e, e + d
    else:
        template, search = d + e, d + e
    if denoise_crops == "search":
        template = e
    elif denoise_crops == "template":
        search = e
    return StageChain(template, search, channel_order=channel_order, precision=precision)
