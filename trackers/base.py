"""What every Siamese tracker shares: frame and box checks, the crop, the chain on the crop, the device.

Frames are H x W x 3 uint8 BGR. Grayscale and BGRA frames are converted (documented, logged once) by
:func:`nighttrack.io.to_bgr_uint8`; a frame of another size than the first raises. Boxes are
(x, y, w, h) float px, 0-based. Crops go to the network as 1 x 3 x S x S float32, BGR, 0-255 (pysot's
convention) after the optional :class:`~nighttrack.chain.StageChain` (template once, search every frame).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from nighttrack.chain import StageChain, patch_planes
from nighttrack.checks import check_box, tracker_frame
from nighttrack.crop import context_size, get_subwindow, pad_colour
from nighttrack.errors import ConfigError, InputContractError
from nighttrack.precision import PRECISIONS, autocast, check_precision, resolve_precision
from nighttrack.types import Box, TrackResult

log = logging.getLogger(__name__)


class SiameseTracker:
    """Base class: subclasses implement :meth:`_init` and :meth:`_track` on checked frames.

    Args:
        net: the network (exposed as ``.net``).
        preprocess: chain applied to the template crop at init and to each search crop, or ``None``.
        device: torch device for the network and the chain (``"cpu"``, ``"cuda"``, ``"cuda:1"``).
        precision: ``"auto"`` (default: ``bf16`` on CPUs with native bf16 units (AMX, AVX-512 BF16) and
            on CUDA, ``fp32`` on other CPUs, where bf16 is emulated and slow), ``"fp32"`` (exact),
            ``"bf16"`` (autocast) or ``"fp16"`` (autocast, CUDA only); see :mod:`nighttrack.precision`.
            ``resolved_precision`` is the one that runs.
        official: reproduce the official quirks named in the docs (see ``docs/trackers.md``).
        variant, preset: the configuration and preset names it was built from (for records).
        channels_last: crops in channels-last memory format (what the ``fast`` network expects).
    """

    name = "siamese"

    def __init__(
        self,
        net: nn.Module,
        preprocess: StageChain | None = None,
        device: str | torch.device = "cpu",
        precision: str = "auto",
        official: bool = False,
        variant: str | None = None,
        preset: str | None = None,
        channels_last: bool = False,
    ):
        check_precision(precision, allowed=PRECISIONS)
        self.device = torch.device(device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise InputContractError(f"device {device!r}: CUDA is not available on this machine; use 'cpu'")
        self.resolved_precision = resolve_precision(precision, self.device)
        if self.resolved_precision == "fp16" and self.device.type == "cpu":
            raise InputContractError("precision fp16 needs a CUDA device; use auto, fp32 or bf16 on the CPU")
        self.net = net.to(self.device).eval()
        self.preprocess = preprocess.to(self.device).eval() if preprocess is not None else None
        self.precision = precision
        self.official = official
        self.variant = variant
        self.preset = preset
        self.channels_last = channels_last
        self._shape: tuple[int, int] | None = None
        self._warned: set[str] = set()
        #: The last search step's response: the S x S map the tracker ranks before its motion priors
        #: (set by each subclass's ``_track``; cell (i, j) sits ``stride`` px apart around the crop
        #: centre); ``None`` before the first ``track``. See :meth:`response_on_crop`.
        self.last_response: np.ndarray | None = None
        #: Where the last search crop was cut: ``(cx, cy, side)`` in frame px (centre, window side),
        #: resized to ``params.instance_size``; ``None`` before the first ``track``.
        self.last_window: tuple[float, float, int] | None = None

    # -- input checks -----------------------------------------------------------------------------
    def _frame(self, frame: np.ndarray) -> np.ndarray:
        return tracker_frame(frame, self._shape)

    # -- crops ------------------------------------------------------------------------------------
    def crop(
        self, frame: np.ndarray, center: Sequence[float], model_size: int, original_size: int, kind: str
    ) -> torch.Tensor:
        """Crop, then the chain: 1 x 3 x model_size^2 float32 tensor on the device, BGR 0-255."""
        patch = get_subwindow(frame, center, model_size, original_size, self._avg)
        fmt = torch.channels_last if self.channels_last else torch.contiguous_format
        if self.preprocess is not None and not self.preprocess.empty:
            # The chain converts the uint8 patch itself: one copy in, one out (see StageChain.run_patch).
            return self.preprocess.run_patch(patch, kind, self.device, fmt)
        # No chain: the same conversion (uint8 planes, then float32; on CUDA the uint8 planes travel).
        return patch_planes(patch, device=self.device).float().contiguous(memory_format=fmt)

    # -- public API -------------------------------------------------------------------------------
    def init(self, frame: np.ndarray, box: Sequence[float]) -> None:
        """Start on ``frame`` (H x W x 3 uint8 BGR) with the target at ``box`` (x, y, w, h px).

        Raises:
            InputContractError: w or h <= 0, a non-finite box, or a box entirely outside the frame.
        """
        self._shape = None
        self.last_response, self.last_window = None, None  # a new sequence: no response yet
        frame = self._frame(frame)
        x, y, w, h = check_box(box, frame.shape, "init box")
        self._shape = frame.shape[:2]
        self._avg = pad_colour(frame, official=self.official)
        with torch.inference_mode(), autocast(self.device, self.resolved_precision):
            self._init(frame, (x, y, w, h))

    def track(self, frame: np.ndarray) -> TrackResult:
        """Locate the target in ``frame``; never a NaN box (a degenerate step keeps the last box, score 0)."""
        if self._shape is None:
            raise InputContractError("track() called before init()")
        frame = self._frame(frame)
        cast = autocast(self.device, self.resolved_precision)
        with torch.inference_mode(), cast, np.errstate(all="ignore"):
            result = self._track(frame)
        if not (np.all(np.isfinite(result.box)) and np.isfinite(result.score)):
            if "nan" not in self._warned:
                log.warning("%s: degenerate response (non-finite box); keeping the last box", self.name)
                self._warned.add("nan")
            self._restore_last()
            return TrackResult(self.last_box(), 0.0)
        return result

    # -- state shared by pysot-style trackers: centre/size, template features -------------------------
    def _init(self, frame: np.ndarray, box: Box) -> None:
        """pysot's init: centre x+(w-1)/2, the template crop of context size, its features, kept once."""
        x, y, w, h = box
        p = self.params
        self.center = np.array([x + (w - 1) / 2, y + (h - 1) / 2])
        self.size = np.array([w, h], dtype=np.float64)
        s_z = round(context_size(w, h, p.context_amount))
        z = self.crop(frame, self.center, p.exemplar_size, s_z, "template")
        self.template_features = self.net.template(z)  # per-sequence state lives here, not in the net
        self._last = (self.center.copy(), self.size.copy())

    def _check_map(self, cls: torch.Tensor, hint: str | None = None) -> None:
        """A one-line ConfigError when the network's S x S map is not the ``score_size`` the
        post-processing expects (a preset built for another crop size); ``hint`` says what to set
        (default: pysot's anchor and point trackers' rule)."""
        if cls.shape[-1] != self.score_size:
            side = cls.shape[-1]
            hint = hint or (
                f"(instance - exemplar) // stride + 1 + base_size = {self.score_size}; check base_size"
            )
            raise ConfigError(f"{self.name}: the network gives a {side}x{side} map but {hint}")

    def _search(self, frame: np.ndarray) -> tuple[dict, float]:
        """pysot's search step: keep the state, crop the search region, run the network once.

        Returns the network outputs and ``scale_z`` (crop pixels per frame pixel).
        """
        p = self.params
        self._last = (self.center.copy(), self.size.copy())
        s_z = context_size(self.size[0], self.size[1], p.context_amount)
        scale_z = p.exemplar_size / s_z
        s_x = s_z * (p.instance_size / p.exemplar_size)
        self.last_window = (float(self.center[0]), float(self.center[1]), round(s_x))
        x = self.crop(frame, self.center, p.instance_size, round(s_x), "search")
        return self.net.track(x, self.template_features), scale_z

    def response_on_crop(self) -> np.ndarray | None:
        """:attr:`last_response` on the search crop's pixel grid: ``instance x instance`` float32.

        Cell k of the S x S map lies at crop pixel ``response_origin(S) + k * stride`` (by default
        ``(instance - 1) / 2 + (k - (S - 1) / 2) * stride``, the anchor / location grid of pysot's
        trackers); between cells the map is interpolated bilinearly (corners aligned), outside the grid's
        span it is NaN (no response there). ``None`` before the first ``track`` or for a tracker that does
        not set :attr:`last_response`.
        """
        if self.last_response is None:
            return None
        p = self.params
        response = torch.as_tensor(np.asarray(self.last_response, np.float32))[None, None]
        cells = response.shape[-1]
        span = (cells - 1) * p.stride + 1
        up = torch.nn.functional.interpolate(response, size=(span, span), mode="bilinear", align_corners=True)
        out = np.full((p.instance_size, p.instance_size), np.nan, np.float32)
        first = round(self.response_origin(cells))
        lo, hi = max(first, 0), min(first + span, p.instance_size)
        out[lo:hi, lo:hi] = up[0, 0].numpy()[lo - first : hi - first, lo - first : hi - first]
        return out

    def response_origin(self, cells: int) -> float:
        """Crop pixel of map cell 0 for an S = ``cells`` map: the grid centred on the crop (pysot's trackers;
        a tracker with another grid, SiamGAT's fixed offset, overrides this)."""
        p = self.params
        return (p.instance_size - 1) / 2 - (cells - 1) / 2 * p.stride

    def _track(self, frame: np.ndarray) -> TrackResult:  # pragma: no cover - abstract
        raise NotImplementedError

    def _restore_last(self) -> None:
        self.center, self.size = self._last

    def last_box(self) -> Box:
        """The current box (x, y, w, h px); official mode keeps pysot's cx - w/2 output (half-pixel quirk)."""
        cx, cy = self.center
        w, h = self.size
        if self.official:
            return (float(cx - w / 2), float(cy - h / 2), float(w), float(h))
        return (float(cx - (w - 1) / 2), float(cy - (h - 1) / 2), float(w), float(h))
