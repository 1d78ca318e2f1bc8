"""The stage contract shared by enhancers and denoisers.

A stage is an ``nn.Module`` mapping an N x 3 x H x W float tensor, **RGB in [0, 1]**, to the same shape
and range, for any H and W: each stage pads, resizes and crops internally as its network needs.
A learned stage exposes its network as ``.net`` (official state_dict keys and official forward).

The helpers every stage family shares live here too: :func:`bgr_to_tensor` and :func:`tensor_to_bgr`
(a frame in and out of the stage contract), :func:`pad_to_multiple` (the one padding rule of the
enhancers and the denoisers), :func:`upsample_bilinear` (their integer-factor upsampling) and
:class:`NetStage` (a fully convolutional network as a stage).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .checks import check_frame, check_image_tensor
from .errors import InputContractError


def bgr_to_tensor(frame: np.ndarray) -> torch.Tensor:
    """H x W x 3 uint8 BGR -> 1 x 3 x H x W float RGB in [0, 1] (a stage's input)."""
    check_frame(frame)
    return (
        torch.from_numpy(np.ascontiguousarray(frame[:, :, ::-1].transpose(2, 0, 1))).float().div_(255.0)[None]
    )


def tensor_to_bgr(x: torch.Tensor) -> np.ndarray:
    """1 x 3 x H x W float RGB in [0, 1] (a stage's output) -> H x W x 3 uint8 BGR (rounded, clamped)."""
    arr = (
        x[0].detach().float().clamp(0, 1).mul(255.0).add_(0.5).to(torch.uint8).permute(1, 2, 0).cpu().numpy()
    )
    return np.ascontiguousarray(arr[:, :, ::-1])


#: Padding modes of :func:`pad_to_multiple`.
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


def _linear_weights(
    n_in: int, n_out: int, align_corners: bool, dtype: torch.dtype, device: str
) -> torch.Tensor:
    """The n_out x n_in matrix of 1-d linear interpolation by an integer factor, torch's own weights.

    Built by interpolating the identity with ``F.interpolate`` itself, so the weights are exactly those
    of torch's bilinear kernel (one row per output sample, two non-zero taps).
    """
    key = (n_in, n_out, align_corners, dtype, device)
    m = _LINEAR_WEIGHTS.get(key)
    if m is None:
        # a normal tensor even when first built under inference_mode: the cache also serves training,
        # where an inference tensor cannot be saved for backward
        with torch.inference_mode(False), torch.no_grad():
            eye = torch.eye(n_in, dtype=dtype, device=device)[:, None, :]
            m = F.interpolate(eye, scale_factor=n_out // n_in, mode="linear", align_corners=align_corners)
            m = m[:, 0, :].t().contiguous()
        if len(_LINEAR_WEIGHTS) > 64:  # a few crop sizes per process; never grow without bound
            _LINEAR_WEIGHTS.clear()
        _LINEAR_WEIGHTS[key] = m
    return m


_LINEAR_WEIGHTS: dict[tuple, torch.Tensor] = {}


def upsample_bilinear(
    x: torch.Tensor, factor: int, align_corners: bool = False, add_to: torch.Tensor | None = None
) -> torch.Tensor:
    """``F.interpolate(x, scale_factor=factor, mode="bilinear", align_corners=...)`` as two matrix products.

    Bilinear upsampling by an integer factor is separable: ``R_h @ x @ R_w^T`` per channel. On CPU this is
    4-25x faster than torch's kernel for the reduced-resolution stages' corrections and DCE++'s curve
    maps (torch's kernel is slow at some factors, e.g. 36 -> 288), and equal to it within float rounding
    (about 1e-7 in [0, 1]). ``add_to`` (N x C x fH x fW) is added inside the second product (one pass).

    Args:
        x: N x C x h x w float tensor.
        factor: integer upsampling factor >= 1.
        align_corners: as in ``F.interpolate``.
        add_to: optional tensor of the output shape to add (not modified).
    Returns:
        N x C x (factor h) x (factor w).
    """
    n, c, h, w = x.shape
    if factor == 1:
        return x if add_to is None else add_to + x
    if torch.onnx.is_in_onnx_export():  # ONNX has Resize (the matrices would be built at trace time)
        up = F.interpolate(x, scale_factor=factor, mode="bilinear", align_corners=align_corners)
        return up if add_to is None else add_to + up
    dev = str(x.device)
    rh = _linear_weights(h, h * factor, align_corners, x.dtype, dev)
    rw_t = _linear_weights(w, w * factor, align_corners, x.dtype, dev).t()
    rows = torch.matmul(rh, x.reshape(n * c, h, w))  # nc x fh x w
    if add_to is None:
        return torch.matmul(rows, rw_t).reshape(n, c, h * factor, w * factor)
    base = add_to.reshape(n * c, h * factor, w * factor)
    return torch.baddbmm(base, rows, rw_t.expand(n * c, w, w * factor)).reshape(n, c, h * factor, w * factor)


@dataclass(frozen=True)
class StageOptions:
    """The options every stage takes; the options class of the rows without others (``none``), and the
    base of the options classes of stages built by :class:`NetStage` (``dncnn``, ``restormer``)."""

    #: Check the shape, range and finiteness of every input (one reduction each; see :class:`Stage`).
    check_inputs: bool = True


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
        return self._checked_output(x, self.process(x))

    def forward_trusted(self, x: torch.Tensor) -> torch.Tensor:
        """:meth:`forward` without the range and finiteness reductions, for callers that guarantee them.

        The chain calls this: its first input is a uint8 crop divided by 255 and every stage's output is
        in [0, 1] by the contract, so checking each stage's input again costs about 0.5 ms per stage and
        crop on CPU for nothing. The shape contract is still checked.
        """
        check_image_tensor(x, f"{self.name} input", check_range=False)
        return self._checked_output(x, self.process(x))

    def _checked_output(self, x: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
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


class NetStage(Stage):
    """A fully convolutional network as a stage: pad to ``multiple``, run, crop back, clamp to [0, 1].

    Any input size; the network runs in float32 and the output keeps the input's dtype.
    """

    def __init__(self, net: nn.Module, name: str, multiple: int = 1, check_inputs: bool = True):
        super().__init__(check_inputs=check_inputs)
        self.net = net.eval()
        self.name = name
        self.multiple = multiple

    def process(self, x: torch.Tensor) -> torch.Tensor:
        padded, h, w = pad_to_multiple(x.float(), self.multiple)
        return self.net(padded)[:, :, :h, :w].clamp(0, 1).to(x.dtype)


def build_identity(entry: object = None, weights: object = None, **options: object) -> Identity:
    """Builder for the registered ``none`` stage (its table row first); ``weights`` must be ``None``;
    ``options``: those of :class:`StageOptions`."""
    from .config import from_mapping

    label = getattr(entry, "label", "stage none")
    if weights is not None:
        raise InputContractError(f"{label} takes no weights")
    typed = from_mapping(StageOptions, options, f"{label} options", noun="option")
    return Identity(check_inputs=typed.check_inputs)
