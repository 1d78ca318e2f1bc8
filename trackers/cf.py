"""Correlation-filter trackers: CSRT, KCF and MOSSE from OpenCV's contrib tracking module.

They need no learned weights and read whole frames (H x W x 3 uint8 BGR), not a 127/255 crop. The
enhancer and denoiser (the :class:`~nighttrack.chain.StageChain`, template stages at ``init``, search
stages at every ``track``) run before them in one of two ways (``chain_region``):

* ``window`` (default): on the region the tracker will search, the last box grown by
  ``window_padding * sqrt(w h)`` on each side (:func:`nighttrack.crop.region_rect`), resized so its longer
  side is ``stage_size`` px, processed, resized back and pasted into a copy of the frame
  (:func:`nighttrack.crop.process_region`); the rest of the frame stays as it was;
* ``frame``: on the whole frame (at ``stage_size``, or at its own size with ``stage_size=0``).

The first frame is processed the same way, around the initial box. OpenCV reports no confidence for
these trackers, so the score is computed here: 0 when OpenCV reports a failed update (the last box is
kept), else the zero-mean normalised cross-correlation of the box's grey patch with the first frame's,
clipped to [0, 1] (:func:`appearance_score`). Deterministic: the same frames give the same boxes.
OpenCV's own threads follow the run's thread count (``nighttrack.executors.set_threads``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from nighttrack.checks import check_box, tracker_frame
from nighttrack.config import from_mapping
from nighttrack.crop import process_region, region_rect
from nighttrack.errors import InputContractError, MissingPackageError
from nighttrack.modes import check_mode
from nighttrack.precision import check_precision
from nighttrack.types import Box, TrackResult

#: Where the chain runs: on the search window around the last box, or on the whole frame.
CHAIN_REGIONS = ("window", "frame")
#: Side (px) of the grey patches compared by :func:`appearance_score`.
SCORE_PATCH = 32


@dataclass(frozen=True)
class RegionOptions:
    """Where the chain runs in front of a frame-level tracker (shared by every CF tracker).

    Attributes:
        chain_region: ``window`` (the search window around the last box) or ``frame`` (the whole frame).
        window_padding: the window is the box grown by this many ``sqrt(w h)`` on each dimension;
            it covers the tracker's own search region (CSRT's padding is 3, KCF's window 2 x the box).
        stage_size: longer side (px) of the image given to the stages; 0: its own size (for ``frame``:
            the full-resolution frame).
    """

    chain_region: str = "window"
    window_padding: float = 3.0
    stage_size: int = 256


@dataclass(frozen=True)
class CSRTOptions(RegionOptions):
    """``cv2.TrackerCSRT_Params`` that matter (OpenCV's defaults; checked against them by a test).

    Attributes:
        padding: search region context in units of sqrt(w h).
        template_size: side (px) the search region is resized to (the filter's area).
        use_hog, use_color_names, use_gray, use_rgb: the feature channels.
        use_segmentation: the colour-histogram spatial reliability mask (CSR-DCF's "S").
        filter_lr: learning rate of the filter (per frame, [0, 1]).
        number_of_scales, scale_step, scale_lr: the scale search (DSST-style: scales, ratio between
            scales, learning rate of the scale filter).
        psr_threshold: peak-to-sidelobe ratio under which OpenCV reports a failed update.
    """

    padding: float = 3.0
    template_size: int = 200
    use_hog: bool = True
    use_color_names: bool = True
    use_gray: bool = True
    use_rgb: bool = False
    use_segmentation: bool = True
    filter_lr: float = 0.02
    number_of_scales: int = 33
    scale_step: float = 1.02
    scale_lr: float = 0.025
    psr_threshold: float = 0.035


@dataclass(frozen=True)
class KCFOptions(RegionOptions):
    """``cv2.TrackerKCF_Params`` that matter (OpenCV's defaults). OpenCV's KCF searches a fixed window of
    2 x the box and keeps the box size (no scale estimation). Its features are grey levels plus colour
    names (PCA-compressed): in OpenCV 5.1 every other ``desc_pca`` / ``desc_npca`` choice fails with an
    empty-matrix error at the first update, so the feature set is not an option.

    Attributes:
        interp_factor: learning rate of the model (per frame, [0, 1]).
        detect_thresh: response peak under which OpenCV reports a failed update.
        sigma: Gaussian kernel bandwidth.
        output_sigma_factor: the regression target's spatial bandwidth (relative to the target size).
        max_patch_size: the window is shrunk to at most this many pixels (area) before the maths.
        compressed_size: PCA-compressed feature dimensions.
    """

    window_padding: float = 2.0
    interp_factor: float = 0.075
    detect_thresh: float = 0.5
    sigma: float = 0.2
    output_sigma_factor: float = 0.0625
    max_patch_size: int = 6400
    compressed_size: int = 2


@dataclass(frozen=True)
class MOSSEOptions(RegionOptions):
    """MOSSE (OpenCV's ``legacy`` module). OpenCV exposes none of its parameters (learning rate 0.2,
    PSR threshold 5.7, on the box's grey patch, no scale estimation); only the chain's region is set here.
    """

    window_padding: float = 2.0


def opencv_fields(options: RegionOptions) -> tuple[str, ...]:
    """The fields of a CF options class that are OpenCV's parameters (all but :class:`RegionOptions`')."""
    region = {f.name for f in fields(RegionOptions)}
    return tuple(f.name for f in fields(options) if f.name not in region)


def _params(params: Any, options: RegionOptions) -> Any:
    """OpenCV's parameter object with every OpenCV field of ``options`` set (an unknown name raises)."""
    for key in opencv_fields(options):
        setattr(params, key, getattr(options, key))
    return params


def _create_csrt(options: CSRTOptions) -> Any:
    import cv2

    return cv2.TrackerCSRT.create(_params(cv2.TrackerCSRT_Params(), options))


def _create_kcf(options: KCFOptions) -> Any:
    import cv2

    return cv2.TrackerKCF.create(_params(cv2.TrackerKCF_Params(), options))


def _create_mosse(options: MOSSEOptions) -> Any:
    import cv2

    return cv2.legacy.TrackerMOSSE_create()


#: kind -> the OpenCV tracker factory of its options (the options class is the family row's).
KINDS = {"csrt": _create_csrt, "kcf": _create_kcf, "mosse": _create_mosse}


def grey_patch(frame: np.ndarray, box: Sequence[float], side: int = SCORE_PATCH) -> np.ndarray | None:
    """The box's grey patch resized to ``side x side`` float32 (``None`` when the box is off the frame)."""
    import cv2

    height, width = frame.shape[:2]
    x, y, w, h = (float(v) for v in box)
    x0, y0 = max(int(round(x)), 0), max(int(round(y)), 0)
    x1, y1 = min(int(round(x + w)), width), min(int(round(y + h)), height)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    patch = cv2.cvtColor(np.ascontiguousarray(frame[y0:y1, x0:x1]), cv2.COLOR_BGR2GRAY)
    return cv2.resize(patch, (side, side), interpolation=cv2.INTER_AREA).astype(np.float32)


def appearance_score(reference: np.ndarray | None, patch: np.ndarray | None) -> float:
    """Zero-mean normalised cross-correlation of two equal grey patches, clipped to [0, 1] (0 when either
    is missing or flat)."""
    if reference is None or patch is None:
        return 0.0
    a = reference - reference.mean()
    b = patch - patch.mean()
    denom = float(np.sqrt((a * a).sum() * (b * b).sum()))
    if denom <= 1e-6:
        return 0.0
    return float(min(max((a * b).sum() / denom, 0.0), 1.0))


class CFTracker:
    """A correlation-filter tracker from OpenCV with the chain run on its search window or on the frame.

    Args:
        kind: ``csrt``, ``kcf`` or ``mosse``.
        options: that kind's options (:class:`CSRTOptions`, :class:`KCFOptions`, :class:`MOSSEOptions`).
        preprocess: the :class:`~nighttrack.chain.StageChain` (``None``: the tracker reads the raw frame).
        device: where the chain runs.

    Attributes:
        name: the kind (``csrt``, ``kcf``, ``mosse``), for displays.
        last_view: the frame the tracker read last (after the chain), H x W x 3 uint8 BGR.
        last_window: the region the chain ran on last, ``(x0, y0, x1, y1)`` px (x1 / y1 exclusive).
    """

    net = None
    variant = None
    preset = None

    def __init__(self, kind: str, options: Any, preprocess: Any = None, device: str = "cpu"):
        if kind not in KINDS:
            raise InputContractError(
                f"correlation-filter tracker: unknown kind {kind!r}; valid: {', '.join(KINDS)}"
            )
        check_mode(f"tracker {kind} option chain_region", options.chain_region, CHAIN_REGIONS)
        if options.stage_size < 0 or options.window_padding < 0:
            raise InputContractError(f"tracker {kind}: stage_size and window_padding must be >= 0")
        self.name = kind
        self.options = options
        self.device = device
        self.preprocess = preprocess.to(device).eval() if preprocess is not None else None
        self._cv: Any = None
        self._box: Box | None = None
        self._shape: tuple[int, int] | None = None  # the first frame's (H, W): later frames must match
        self._reference: np.ndarray | None = None
        self.last_view: np.ndarray | None = None
        self.last_window: tuple[int, int, int, int] | None = None

    # -- the chain in front of the tracker ------------------------------------------------------------
    def region(self, frame_shape: Sequence[int], box: Sequence[float]) -> tuple[int, int, int, int]:
        """Where the chain runs for a frame of ``frame_shape`` when the last box is ``box``."""
        if self.options.chain_region == "frame":
            return 0, 0, int(frame_shape[1]), int(frame_shape[0])
        return region_rect(box, frame_shape, self.options.window_padding)

    def view(self, frame: np.ndarray, box: Sequence[float], kind: str = "search") -> np.ndarray:
        """``frame`` as the tracker reads it: the chain's ``kind`` stages on :meth:`region` (the frame
        itself when there is no chain)."""
        if self.preprocess is None or self.preprocess.empty:
            self.last_window = None
            return frame
        rect = self.region(frame.shape, box)
        self.last_window = rect
        return process_region(
            frame,
            rect,
            self.options.stage_size,
            lambda img: self.preprocess.run_image(img, kind, self.device),
        )

    # -- the tracker API ------------------------------------------------------------------------------
    def init(self, frame: np.ndarray, box: Sequence[float]) -> None:
        """Start on ``frame`` (H x W x 3 uint8 BGR) with the target at ``box`` (x, y, w, h px)."""
        frame = tracker_frame(frame)
        box = check_box(box, frame.shape, "init box")
        self._shape = frame.shape[:2]
        view = self.view(frame, box, "template")
        self._cv = KINDS[self.name](self.options)
        ok = self._cv.init(view, tuple(int(round(v)) for v in box))
        if ok is False:  # the legacy API says so; the new one returns None
            raise InputContractError(f"tracker {self.name}: OpenCV could not start on the init box {box}")
        self._box = box
        self._reference = grey_patch(view, box)
        self.last_view = view

    def track(self, frame: np.ndarray) -> TrackResult:
        """Locate the target in ``frame``; a failed update keeps the last box with score 0."""
        if self._cv is None or self._box is None:
            raise InputContractError("track() called before init()")
        frame = tracker_frame(frame, self._shape)
        view = self.view(frame, self._box, "search")
        self.last_view = view
        ok, found = self._cv.update(view)
        box = tuple(float(v) for v in found) if ok else None
        if box is None or not np.all(np.isfinite(box)) or box[2] <= 0 or box[3] <= 0:
            return TrackResult(self._box, 0.0)
        self._box = box
        return TrackResult(box, appearance_score(self._reference, grey_patch(view, box)))

    def last_box(self) -> Box | None:
        """The current box (x, y, w, h px), ``None`` before ``init``."""
        return self._box

    def describe(self) -> dict[str, Any]:
        """The kind and every option, for records."""
        return {"kind": self.name, **asdict(self.options)}


def build_cf(
    entry: Any,
    variant: str | None = None,
    weights: Any = None,
    preprocess: Any = None,
    device: str = "cpu",
    precision: str = "auto",
    preset: str | None = None,
    *,
    kind: str,
    **options: Any,
) -> CFTracker:
    """A correlation-filter tracker from its family table row (``kind`` from the row's ``kwargs``).

    Raises:
        InputContractError: a variant, weights or preset (these trackers have none).
        ConfigError: an unknown option or a wrong type (one line, listing the valid options).
        MissingPackageError: OpenCV without its contrib tracking module.
    """
    if variant is not None or weights is not None or preset is not None:
        raise InputContractError(f"tracker {entry.name!r} takes no variant, weights or preset (only options)")
    check_precision(precision)
    opts = from_mapping(entry.options_class(), options, f"tracker {entry.name} options", noun="option")
    import cv2

    if not hasattr(cv2, "TrackerCSRT") or not hasattr(cv2, "legacy"):
        raise MissingPackageError(
            f"tracker {entry.name}: this OpenCV ({cv2.__version__}) has no contrib tracking module; "
            "pip install opencv-contrib-python-headless (and uninstall opencv-python-headless)"
        )
    return CFTracker(kind, opts, preprocess, device)
