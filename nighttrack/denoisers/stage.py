"""CGDenoiser as a stage: any N x 3 x H x W RGB [0, 1] in, the same out.

Two resolution handlings:

* ``official`` (the released tracker wrapper, spec §4.3): reflect-pad bottom/right to a multiple of 8
  (H -> ((H + 8) // 8) * 8 when H % 8 != 0), resize to 256 x 256 (bilinear, align_corners=False, no
  antialias, as the original torchvision did), run, resize back, clamp to [0, 1], crop. The official
  code resizes only when the *height* differs from 256 (quirk 2, ``height-only-resize``: a 256-high but
  not 256-wide input then crashes); by default both sides are checked.
* ``native`` (our extension): reflect-pad to a multiple of 4, run the size-agnostic network at the crop's
  own size (no resize), clamp, crop. Cheaper for 127 x 127 templates, no resampling blur.
* ``half`` (our extension, for CPU speed): reflect-pad to a multiple of 8, halve by 2 x 2 averaging, run
  the network there, and add its correction (output - input at half size), bilinearly doubled, to the
  full-size crop; clamp, crop. About 4x cheaper than ``native``. What it removes is the noise below half
  the crop's Nyquist frequency: on calibrated night footage, after the camera's own noise reduction,
  that is the blotchy colour noise and the block steps, while the crop's fine detail passes untouched.
  Weights for it are trained on pairs halved the same way, or through this path itself (a training
  preset's ``resolution: half``).
* ``quarter`` (our extension): the same scheme with 4 x 4 averaging and the correction upsampled x4;
  about 4x cheaper again. It removes only what lies below a quarter of the crop's Nyquist frequency,
  which is the band the tracker's stride-8 features see most of.

The official inference draws fresh N(0, I) latents from torch's global RNG on every call (quirk 1,
``stochastic-latents``); by default the latents are the prior mean (zeros) and the output is
deterministic. ``latent="sample"`` with a ``seed`` gives reproducible samples from a private generator.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import torch
import torch.nn.functional as F

from ..compiling import LazyCompiled, WeightsWatch
from ..errors import InputContractError
from ..precision import PRECISIONS as PRECISIONS  # re-exported: it was defined here
from ..precision import autocast, check_precision
from ..stage import Stage, pad_to_multiple, upsample_bilinear
from .blocks import set_kernels
from .cgd import CGD
from .config import REDUCTION, RESOLUTIONS

#: The only input size of the official network.
OFFICIAL_SIZE = 256
#: The named official quirks a stage can reproduce (spec §9 numbering).
QUIRKS = ("stochastic-latents", "height-only-resize")
#: ``compile`` options of the stage (see :class:`CGDStage`).
COMPILE_MODES = ("none", "kernels", "network")


def resize(x: torch.Tensor, h: int, w: int) -> torch.Tensor:
    """Bilinear resize with align_corners=False and no antialias (the original environment's Resize)."""
    if x.shape[2] == h and x.shape[3] == w:
        return x
    return F.interpolate(x, size=(h, w), mode="bilinear", align_corners=False, antialias=False)


def reduce(x: torch.Tensor, factor: int) -> torch.Tensor:
    """N x C x H x W (H, W multiples of ``factor``) -> N x C x H/f x W/f by f x f averaging.

    The input of the reduced resolutions (``half``: f = 2, ``quarter``: f = 4).
    """
    return F.avg_pool2d(x, factor)


def add_upsampled_correction(
    x: torch.Tensor, small: torch.Tensor, small_out: torch.Tensor, factor: int
) -> torch.Tensor:
    """``x`` plus the network's correction at reduced size (``small_out - small``), bilinearly upsampled.

    The reduced resolutions' output before clamping; training through it (``resolution: half`` or
    ``quarter`` in a training preset) uses the same function, so the weights learn what the stage does.
    """
    return upsample_bilinear(small_out - small, factor, add_to=x)


def run_reduced(run: Callable[[torch.Tensor], torch.Tensor], x: torch.Tensor, factor: int) -> torch.Tensor:
    """A reduced resolution end to end: pad ``x`` to a multiple of 4 x ``factor``, reduce, ``run``, add the
    upsampled correction. Returns the padded-size output, not clamped (crop with ``[..., :h, :w]``)."""
    y, _, _ = pad_to_multiple(x, 4 * factor)  # the network needs multiples of 4 at the reduced size
    small = reduce(y, factor)
    return add_upsampled_correction(y, small, run(small), factor)


def official_pad_size(n: int) -> int:
    """The official wrapper's pad-to-8 rule: n if n % 8 == 0 else ((n + 8) // 8) * 8."""
    return n if n % 8 == 0 else ((n + 8) // 8) * 8


class CGDStage(Stage):
    """The ``cgd`` stage.

    Args:
        net: the network (:class:`~nighttrack.denoisers.cgd.CGD`), exposed as ``.net``.
        resolution: ``official`` (pad to 8, resize to 256 and back), ``native`` (run at crop size) or
            ``half`` (run at half size, add the doubled correction; see the module docstring).
        precision: ``None`` (default): the stage computes in its caller's precision, the autocast that
            the chain (and so the run's ``--precision``) opened, fp32 outside any; or ``fp32``, ``bf16``
            (fast on CPU AMX / CUDA, emulated elsewhere), ``fp16`` (CUDA) or ``auto`` to open its own
            autocast (:func:`nighttrack.precision.autocast`) when run on its own. A run passes its
            resolved precision here (:meth:`nighttrack.pipeline.RunSpec.build_stages`).
        quirks: official quirks to reproduce (see :data:`QUIRKS`).
        channels_last: run the network in channels-last memory format (faster convolutions on CPU).
        check_inputs: validate shape and range of every input.
        compile: inference speed-ups with ``torch.compile`` (CPU needs a C++ compiler; without one, or if
            compiling fails, the stage logs a warning and runs eagerly; the maths is the same):
            ``none`` (default); ``kernels``: LayerNorm and the attention map as compiled kernels (a few
            seconds per input size); ``network``: the whole network compiled with frozen weights
            (inductor ``freezing``: weight casts folded, weights prepacked, convolutions fused with their
            pointwise ops; about 45 s per input size on this CPU, recompiled after the weights change).
    """

    name = "cgd"

    def __init__(
        self,
        net: CGD,
        resolution: str = "official",
        precision: str | None = None,
        quirks: Iterable[str] = (),
        channels_last: bool = True,
        check_inputs: bool = True,
        compile: str = "none",
    ):
        super().__init__(check_inputs=check_inputs)
        if resolution not in RESOLUTIONS:
            raise InputContractError(f"cgd resolution: expected one of {RESOLUTIONS}, got {resolution!r}")
        if precision is not None:
            check_precision(precision, "cgd precision")
        if compile not in COMPILE_MODES:
            raise InputContractError(f"cgd compile: expected one of {COMPILE_MODES}, got {compile!r}")
        quirks = tuple(quirks)
        unknown = [q for q in quirks if q not in QUIRKS]
        if unknown:
            raise InputContractError(f"cgd quirks: unknown {unknown}; valid: {', '.join(QUIRKS)}")
        self.net = net
        self.resolution = resolution
        self.precision = precision
        self.quirks = quirks
        self.channels_last = channels_last
        if "stochastic-latents" in quirks:
            net.latent, net.generator = "sample", None
        if channels_last:
            self.net.to(memory_format=torch.channels_last)
        self.compile = compile
        set_kernels(self.net, "compiled" if compile == "kernels" else "eager")
        network = compile == "network"
        self._compiled = LazyCompiled(net, {"freezing": True}, "cgd network") if network else None
        self._watch: WeightsWatch | None = None  # the weights as compiled (set at the first compiled call)

    def extra_repr(self) -> str:
        return (
            f"name={self.name!r}, config={self.net.config.name!r}, variant={self.net.config.variant!r}, "
            f"resolution={self.resolution!r}, latent={self.net.latent!r}, precision={self.precision!r}"
        )

    def _run(self, x: torch.Tensor) -> torch.Tensor:
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        net = self.net
        if self._compiled is not None and not torch.is_grad_enabled() and not self.net.training:
            if self._watch is None:
                self._watch = WeightsWatch(self.net)
            elif self._watch.changed():  # frozen weights are stale (the reset clears every compiled cache)
                self._compiled.reset()
            net = self._compiled
        if self.precision is None:  # the caller's autocast (the chain's: the run's precision)
            return net(x).float()
        with autocast(x.device, self.precision):
            return net(x).float()

    def process(self, x: torch.Tensor) -> torch.Tensor:
        h, w = x.shape[2], x.shape[3]
        dtype = x.dtype
        x = x.float()
        if self.resolution == "official":
            ph, pw = official_pad_size(h), official_pad_size(w)
            y, _, _ = pad_to_multiple(x, 8)  # to (ph, pw): official_pad_size is the multiple of 8
            if "height-only-resize" in self.quirks:
                needs = ph != OFFICIAL_SIZE
            else:
                needs = (ph, pw) != (OFFICIAL_SIZE, OFFICIAL_SIZE)
            if needs:
                y = resize(self._run(resize(y, OFFICIAL_SIZE, OFFICIAL_SIZE)), ph, pw)
            else:
                y = self._run(y)
        elif self.resolution in REDUCTION:
            y = run_reduced(self._run, x, REDUCTION[self.resolution])
        else:
            y = self._run(pad_to_multiple(x, 4)[0])
        return y[:, :, :h, :w].clamp(0.0, 1.0).to(dtype).contiguous()
