"""Zero-DCE++ ("DCE++"): the official network (keys ``e_conv1..7.{depth,point}_conv``) and its stage.

The network (:class:`DCENet`) follows the official ``enhance_net_nopool`` exactly (specs/enhancers.md
§1.1): seven depthwise-separable blocks of 32 features, the curve maps computed on an image downsampled
by ``scale_factor`` (bilinear, ``align_corners=False``) and brought back with ``align_corners=True``
(the official mismatch, kept because the weights expect it), and one shared 3-channel curve applied 8
times: ``x <- x + r * (x^2 - x)``. Its forward returns ``(enhanced, r)``, unclamped, and needs H and W
to be multiples of ``scale_factor``.

The stage (:class:`DCEEnhancer`) is the CGDenoiser wrapper's behaviour: reflect-pad bottom/right to a
multiple of the scale factor, run, crop back, clamp to [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from nighttrack.errors import InputContractError
from nighttrack.stage import PAD_MODES, pad_to_multiple, upsample_bilinear

from .base import LearnedEnhancer

#: Feature width and number of curve iterations of the official network.
NUMBER_F = 32
ITERATIONS = 8


class DepthwiseSeparable(nn.Module):
    """Depthwise 3x3 (bias) then pointwise 1x1 (bias), nothing in between (official ``CSDN_Tem``)."""

    def __init__(self, in_ch: int, out_ch: int):
        super().__init__()
        self.depth_conv = nn.Conv2d(in_ch, in_ch, kernel_size=3, stride=1, padding=1, groups=in_ch)
        self.point_conv = nn.Conv2d(in_ch, out_ch, kernel_size=1, stride=1, padding=0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.point_conv(self.depth_conv(x))


def apply_curve(x: torch.Tensor, r: torch.Tensor, iterations: int = ITERATIONS) -> torch.Tensor:
    """The shared quadratic curve, ``iterations`` times: ``x <- x + r * (x^2 - x)``.

    Args:
        x: N x 3 x H x W image, RGB in [0, 1].
        r: N x 3 x H x W curve map in (-1, 1) (negative brightens; the paper's alpha is ``-r``).
    """
    # the plain form under autograd and under ONNX export (in-place ops with out= do not export)
    if (torch.is_grad_enabled() and (x.requires_grad or r.requires_grad)) or torch.onnx.is_in_onnx_export():
        for _ in range(iterations):
            x = x + r * (torch.pow(x, 2) - x)
        return x
    # Inference: the same operations in the same order, in place on one temporary and one output
    # (x * x is what torch computes for pow(x, 2)): 2 buffers instead of 4 new tensors per iteration.
    x = x.clone()
    t = torch.empty_like(x)
    for _ in range(iterations):
        torch.mul(x, x, out=t)
        x.add_(t.sub_(x).mul_(r))
    return x


class DCENet(nn.Module):
    """The official Zero-DCE++ network (10,561 parameters; official state_dict keys).

    Args:
        scale_factor: integer s >= 1; the curve maps are estimated at 1/s resolution.
    """

    def __init__(self, scale_factor: int = 1):
        super().__init__()
        if int(scale_factor) != scale_factor or scale_factor < 1:
            raise InputContractError(f"scale_factor: expected an integer >= 1, got {scale_factor!r}")
        self.scale_factor = int(scale_factor)
        f = NUMBER_F
        self.relu = nn.ReLU(inplace=True)
        self.e_conv1 = DepthwiseSeparable(3, f)
        self.e_conv2 = DepthwiseSeparable(f, f)
        self.e_conv3 = DepthwiseSeparable(f, f)
        self.e_conv4 = DepthwiseSeparable(f, f)
        self.e_conv5 = DepthwiseSeparable(2 * f, f)
        self.e_conv6 = DepthwiseSeparable(2 * f, f)
        self.e_conv7 = DepthwiseSeparable(2 * f, 3)

    def curve_maps(self, x: torch.Tensor) -> torch.Tensor:
        """The 3-channel curve map r (N x 3 x H x W, in (-1, 1)) for an RGB [0, 1] input."""
        s = self.scale_factor
        x_down = x if s == 1 else F.interpolate(x, scale_factor=1 / s, mode="bilinear")
        x1 = self.relu(self.e_conv1(x_down))
        x2 = self.relu(self.e_conv2(x1))
        x3 = self.relu(self.e_conv3(x2))
        x4 = self.relu(self.e_conv4(x3))
        x5 = self.relu(self.e_conv5(torch.cat([x3, x4], 1)))
        x6 = self.relu(self.e_conv6(torch.cat([x2, x5], 1)))
        r = torch.tanh(self.e_conv7(torch.cat([x1, x6], 1)))
        if s != 1:  # the official up-sampling uses align_corners=True (down-sampling did not)
            r = upsample_bilinear(r, s, align_corners=True)
        return r

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Official forward: ``(enhanced, r)``; H and W must be multiples of ``scale_factor``."""
        s = self.scale_factor
        if s != 1 and (x.shape[-2] % s or x.shape[-1] % s):
            raise InputContractError(
                f"DCENet: H and W must be multiples of scale_factor {s}, got {tuple(x.shape[-2:])}; "
                "use the DCEEnhancer stage, which pads"
            )
        r = self.curve_maps(x)
        return apply_curve(x, r), r


@dataclass(frozen=True)
class DCEOptions:
    """Options of the ``dce`` stage (the defaults are these; ``build_enhancer("dce", **options)`` overrides).

    Attributes:
        scale_factor: curve maps estimated at 1/s resolution (12 in the official test and CGDenoiser code).
        pad_mode: ``reflect`` (CGDenoiser) or ``replicate``, bottom/right to a multiple of s.
        clamp: clamp the output to [0, 1] (CGDenoiser does; the network does not).
    """

    scale_factor: int = 12
    pad_mode: str = "reflect"
    clamp: bool = True


class DCEEnhancer(LearnedEnhancer):
    """The ``dce`` stage: pad to a multiple of s, :class:`DCENet`, crop back, clamp.

    Input and output: N x 3 x H x W float RGB in [0, 1], any H and W.
    """

    name = "dce"

    def __init__(self, options: DCEOptions | None = None, check_inputs: bool = True):
        options = options or DCEOptions()
        if options.pad_mode not in PAD_MODES:
            raise InputContractError(
                f"dce pad_mode: expected one of {', '.join(PAD_MODES)}, got {options.pad_mode!r}"
            )
        super().__init__(DCENet(options.scale_factor), clamp=options.clamp, check_inputs=check_inputs)
        self.options = options

    def process(self, x: torch.Tensor) -> torch.Tensor:
        padded, h, w = pad_to_multiple(self.to_net(x), self.net.scale_factor, self.options.pad_mode)
        out, _ = self.net(padded)
        return self.finish(out[..., :h, :w]).to(x.dtype)
