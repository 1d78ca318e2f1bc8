"""Realism report: how much a folder of frames looks like real night footage.

Every statistic is a pure function of one H x W x 3 uint8 **BGR** frame (as ``cv2.imread`` gives it)
and is computed on float planes, so sub-DN noise is not rounded away:

* luminance ``Y`` = 0.299 R + 0.587 G + 0.114 B (BT.601, 0..255 DN);
* chroma ``Cr`` = 0.713 (R - Y), ``Cb`` = 0.564 (B - Y) (OpenCV's YCrCb scale, offset 128 dropped).

:func:`frame_stats` returns all of them as one flat ``dict[str, float]`` (keys in :data:`STAT_KEYS`):

==========================  ======  ========================================================================
key                         unit    meaning
==========================  ======  ========================================================================
``luma_median``             DN      median of Y
``luma_p10``, ``luma_p90``  DN      10th / 90th percentile of Y
``luma_frac_below_10``      0..1    fraction of pixels with Y < 10 DN
``noise_sigma``             DN      noise standard deviation of Y at native resolution (wavelet MAD,
                                    ``skimage.restoration.estimate_sigma``)
``noise_sigma_nonflat``     DN      the same leaving out perfectly flat regions (see
                                    :func:`plane_noise_sigma`)
``noise_slope``             DN      b of sigma^2 = a + b * mean over brightness bins (signal dependence)
``noise_intercept``         DN^2    a of the same fit (the signal-independent noise variance)
``blockiness_luma``         ratio   mean |step| of Y across 8 px block boundaries / inside blocks (1 = none)
``blockiness_chroma``       ratio   the same on Cr and Cb (mean of the two) at 8 px boundaries
``blockiness_chroma16``     ratio   the same on Cr and Cb at 16 px boundaries (4:2:0 chroma DCT blocks)
``chroma_luma_noise``       ratio   non-flat wavelet noise sigma of chroma (mean of Cr, Cb) / that of Y
``cast_rg``, ``cast_bg``    ratio   R/G and B/G of the mean colour of mid-tone pixels
``midtone_fraction``        0..1    fraction of pixels with Y in the mid-tone range of the colour cast
==========================  ======  ========================================================================

A statistic that a frame cannot give (a flat frame has no steps, too few usable brightness bins for the
noise fit, an all-black frame has no colour) is NaN; summaries ignore NaN frames.

:func:`folder_stats` measures a folder (frames directly in it, or a benchmark root with
``data_seq/<seq>/*``) and gives per statistic the median, p10 and p90 over frames; :func:`compare` tells
for each statistic whether a folder's median lies inside a reference folder's p10-p90 range;
:func:`realism_table` prints them (3 decimals, as :mod:`.report`), :func:`realism_json` gives the JSON.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nighttrack.checks import check_frame
from nighttrack.errors import DataFormatError, InputContractError, MissingDataError
from nighttrack.io import IMAGE_EXTENSIONS
from nighttrack.tables import DECIMALS, text_table

log = logging.getLogger(__name__)

#: BT.601 luma weights of R, G, B.
LUMA_WEIGHTS_RGB = (0.299, 0.587, 0.114)
#: OpenCV's YCrCb chroma scales: Cr = CR_SCALE (R - Y), Cb = CB_SCALE (B - Y) (offset 128 omitted).
CR_SCALE = 0.713
CB_SCALE = 0.564
#: Luminance below which a pixel counts as "near black" for ``luma_frac_below_10`` (DN).
DARK_THRESHOLD_DN = 10.0
#: Percentiles reported for the luminance of a frame and for a statistic over frames.
LOW_PERCENTILE = 10.0
HIGH_PERCENTILE = 90.0

#: Wavelet of the noise estimator (skimage's ``estimate_sigma``: Daubechies 2, one level).
WAVELET = "db2"
#: Wavelet coefficients at or below this (DN) are float round-off of flat regions (``skip_flat``).
WAVELET_ZERO_TOL_DN = 1e-6
#: MAD of a unit normal (its 75th percentile): sigma = MAD / MAD_TO_SIGMA.
MAD_TO_SIGMA = 0.6744897501960817

#: Side of the square tiles of the signal-dependent noise fit (pixels).
NOISE_TILE = 16
#: Width of the brightness bins the tiles are grouped into (DN of tile mean Y).
NOISE_BIN_WIDTH_DN = 4.0
#: Tiles a bin needs to enter the fit; fewer give a noisy median.
NOISE_MIN_TILES_PER_BIN = 8
#: Usable bins the fit needs (a line through fewer points says nothing about the slope).
NOISE_MIN_BINS = 3
#: Largest fraction of clipped pixels (Y within CLIP_MARGIN_DN of 0 or 255) of a usable tile: clipping
#: hides noise.
NOISE_MAX_CLIPPED_FRACTION = 0.01
CLIP_MARGIN_DN = 0.5
#: High-pass kernel of the tile residual (Immerkaer 1996): zero on constant, linear and bilinear signal.
_HIGH_PASS = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
#: Variance gain of that kernel on white noise: sum of its squared taps.
_HIGH_PASS_GAIN = float((_HIGH_PASS**2).sum())

#: JPEG DCT block side (pixels); chroma blocks of 4:2:0 video/JPEG cover twice that at full resolution.
JPEG_BLOCK = 8
CHROMA_420_BLOCK = 2 * JPEG_BLOCK
#: Below this mean |step| inside blocks (DN) a plane is flat (float round-off only: the chroma of a grey
#: image) and its blockiness undefined (NaN).
MIN_INSIDE_STEP_DN = 1e-3

#: Luminance range of the mid-tone pixels of the colour cast (DN, inclusive).
MIDTONE_RANGE_DN = (30.0, 200.0)
#: Mid-tone pixels the cast needs, as a fraction of the frame; else it uses the brightest quarter.
MIN_MIDTONE_FRACTION = 0.01
#: Percentile of Y above which pixels make the fallback colour-cast sample (the brightest quarter).
CAST_FALLBACK_PERCENTILE = 75.0

#: Keys of :func:`frame_stats`, in table order.
STAT_KEYS = (
    "luma_median",
    "luma_p10",
    "luma_p90",
    "luma_frac_below_10",
    "noise_sigma",
    "noise_sigma_nonflat",
    "noise_slope",
    "noise_intercept",
    "blockiness_luma",
    "blockiness_chroma",
    "blockiness_chroma16",
    "chroma_luma_noise",
    "cast_rg",
    "cast_bg",
    "midtone_fraction",
)


# --------------------------------------------------------------------------------------------------
# planes


def luminance(frame_bgr: np.ndarray) -> np.ndarray:
    """BT.601 luminance Y of a BGR uint8 frame: H x W float32 in 0..255 DN (not rounded)."""
    check_frame(frame_bgr)
    b, g, r = (frame_bgr[:, :, i].astype(np.float32) for i in range(3))
    wr, wg, wb = LUMA_WEIGHTS_RGB
    return wr * r + wg * g + wb * b


def chroma(frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chroma planes (Cr, Cb) of a BGR uint8 frame: two H x W float32 arrays in DN, centred on 0."""
    return _chroma_planes(frame_bgr, luminance(frame_bgr))


def _chroma_planes(frame_bgr: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = frame_bgr[:, :, 2].astype(np.float32)
    b = frame_bgr[:, :, 0].astype(np.float32)
    return CR_SCALE * (r - y), CB_SCALE * (b - y)


# --------------------------------------------------------------------------------------------------
# per-frame statistics: each public function takes a frame; the ``_*_planes`` helpers let
# :func:`frame_stats` convert a (possibly 4K) frame to float planes once.


def _luma_stats_planes(y: np.ndarray) -> dict[str, float]:
    p10, median, p90 = np.percentile(y, (LOW_PERCENTILE, 50.0, HIGH_PERCENTILE))
    return {
        "luma_median": float(median),
        "luma_p10": float(p10),
        "luma_p90": float(p90),
        "luma_frac_below_10": float(np.mean(y < DARK_THRESHOLD_DN)),
    }


def luma_stats(frame_bgr: np.ndarray) -> dict[str, float]:
    """Luminance distribution of a frame.

    Returns:
        ``luma_median``, ``luma_p10``, ``luma_p90`` (DN, 0..255) and ``luma_frac_below_10`` (fraction of
        pixels with Y < 10 DN, 0..1).
    """
    return _luma_stats_planes(luminance(frame_bgr))


def _hh_detail(plane: np.ndarray) -> np.ndarray | None:
    """Absolute diagonal (HH) coefficients of a one-level db2 wavelet transform, or None if too small."""
    import pywt

    plane = np.asarray(plane, np.float64)
    if plane.ndim != 2 or min(plane.shape) < 2:
        return None
    return np.abs(pywt.dwtn(plane, WAVELET)["dd"])


def _mad_sigma(detail: np.ndarray | None, zero_tol: float) -> float:
    if detail is None:
        return float("nan")
    detail = detail[detail > zero_tol]
    return float(np.median(detail)) / MAD_TO_SIGMA if detail.size else float("nan")


def plane_noise_sigma(plane: np.ndarray, skip_flat: bool = False) -> float:
    """Robust noise sigma of one H x W plane in its own units (wavelet MAD).

    Median absolute diagonal (HH) coefficient of a one-level db2 wavelet transform / 0.6745. Image
    structure hardly reaches the HH band, so this measures the noise of smooth and textured images alike.

    Args:
        plane: H x W array (any real dtype), e.g. Y in DN.
        skip_flat: False: ``skimage.restoration.estimate_sigma`` exactly (only exact-zero coefficients
            are left out; the calibration tables of docs/results.md use it). Its treatment of flat regions is
            arbitrary: an exactly black region is left out, but a flat region at 7 DN gives float
            round-off coefficients (~1e-15) that count as zero noise, and once they are most of the
            frame (a dark JPEG whose noise was quantised away) the estimate collapses to ~0. True: every
            coefficient at or below :data:`WAVELET_ZERO_TOL_DN` is left out, i.e. the noise of the
            non-flat part of the plane.

    Returns:
        sigma in the plane's units; NaN for a plane smaller than 2 x 2 or without non-zero coefficients.
    """
    return _mad_sigma(_hh_detail(plane), WAVELET_ZERO_TOL_DN if skip_flat else 0.0)


def noise_sigma(frame_bgr: np.ndarray, skip_flat: bool = False) -> float:
    """Noise standard deviation of the luminance at the frame's resolution (DN, wavelet MAD).

    :func:`plane_noise_sigma` on the float Y plane (``skip_flat`` as there); recovers Gaussian noise
    added to a smooth image to a few per cent (uint8 rounding adds 1/12 DN^2 of variance).
    """
    return plane_noise_sigma(luminance(frame_bgr), skip_flat=skip_flat)


def _tile_view(plane: np.ndarray, tile: int) -> np.ndarray:
    """``plane`` cropped to whole tiles and viewed as (rows, cols, tile * tile)."""
    th, tw = plane.shape[0] // tile, plane.shape[1] // tile
    cropped = plane[: th * tile, : tw * tile]
    return cropped.reshape(th, tile, tw, tile).transpose(0, 2, 1, 3).reshape(th, tw, tile * tile)


def _noise_curve_planes(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import cv2

    empty = (np.zeros(0), np.zeros(0), np.zeros(0, int))
    if min(y.shape) < NOISE_TILE:
        return empty
    residual = cv2.filter2D(y, cv2.CV_32F, _HIGH_PASS, borderType=cv2.BORDER_REFLECT_101)
    tiles_y = _tile_view(y, NOISE_TILE)
    tiles_r = _tile_view(residual, NOISE_TILE)
    # The outermost tiles see a mirrored neighbourhood on one side, which is not the image's noise.
    interior = np.zeros(tiles_y.shape[:2], bool)
    interior[1:-1, 1:-1] = True
    clipped = np.mean((tiles_y <= CLIP_MARGIN_DN) | (tiles_y >= 255.0 - CLIP_MARGIN_DN), axis=2)
    use = interior & (clipped <= NOISE_MAX_CLIPPED_FRACTION)
    means = tiles_y.mean(axis=2)[use]
    variances = tiles_r.var(axis=2)[use] / _HIGH_PASS_GAIN
    bins = np.floor(means / NOISE_BIN_WIDTH_DN).astype(int)
    out_mean, out_var, out_count = [], [], []
    for b in np.unique(bins):
        members = bins == b
        n = int(members.sum())
        if n < NOISE_MIN_TILES_PER_BIN:
            continue
        out_mean.append(float(means[members].mean()))
        out_var.append(float(np.median(variances[members])))
        out_count.append(n)
    if not out_mean:
        return empty
    return np.asarray(out_mean), np.asarray(out_var), np.asarray(out_count, int)


def noise_curve(frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local noise variance of Y against brightness, one point per usable brightness bin.

    Each 16 x 16 tile gives its mean Y and the variance of its high-pass residual (the 3 x 3 Immerkaer
    kernel, which removes constant, linear and bilinear signal, divided by its white-noise gain 36).
    The variance, not a MAD, because a MAD of uint8 data with sub-DN noise collapses to 0. Tiles are
    grouped in 4 DN bins of their mean; a bin's noise variance is the median over its tiles, so the
    tiles crossing edges or texture (a minority in each bin) do not count. The outermost ring of tiles,
    tiles with more than 1 % clipped pixels and bins with fewer than 8 tiles are dropped.

    Returns:
        ``(means, variances, counts)``: per usable bin the mean Y of its tiles (DN), the noise
        variance (DN^2) and the number of tiles; three 1-D arrays of the same length (possibly 0).
    """
    return _noise_curve_planes(luminance(frame_bgr))


def _noise_slope_planes(y: np.ndarray) -> dict[str, float]:
    means, variances, counts = _noise_curve_planes(y)
    if len(means) < NOISE_MIN_BINS:
        return {"noise_slope": float("nan"), "noise_intercept": float("nan")}
    # np.polyfit weights multiply the residuals: sqrt(count) weights the squared residuals by count.
    slope, intercept = np.polyfit(means, variances, 1, w=np.sqrt(counts))
    return {"noise_slope": float(slope), "noise_intercept": float(intercept)}


def noise_slope(frame_bgr: np.ndarray) -> dict[str, float]:
    """Signal dependence of the luminance noise: the line sigma^2 = a + b * mean over brightness bins.

    Least squares over the bins of :func:`noise_curve`, each weighted by its tile count. For shot noise
    (variance proportional to the signal) ``b`` is the gain in DN; for constant-variance noise it is ~0.

    Returns:
        ``noise_slope`` (b, DN) and ``noise_intercept`` (a, DN^2); both NaN when fewer than 3 bins are
        usable (a frame too small, too uniform in brightness or too clipped).
    """
    return _noise_slope_planes(luminance(frame_bgr))


def _block_ratios(plane: np.ndarray, periods: Sequence[int]) -> list[float]:
    plane = np.asarray(plane, np.float32)
    if plane.ndim != 2:
        raise InputContractError(f"plane: expected an H x W array, got shape {plane.shape}")
    boundary_sum = np.zeros(len(periods))
    boundary_n = np.zeros(len(periods))
    inside_sum = inside_n = 0.0
    for steps in (np.abs(np.diff(plane, axis=1)), np.abs(np.diff(plane, axis=0)).T):
        # steps[:, j] is the step between column j and j + 1: on a boundary when j + 1 is a multiple.
        after = np.arange(1, steps.shape[1] + 1)
        column_sums = steps.sum(axis=0, dtype=np.float64)
        inside = after % JPEG_BLOCK != 0
        inside_sum += float(column_sums[inside].sum())
        inside_n += float(inside.sum()) * steps.shape[0]
        for i, period in enumerate(periods):
            on_boundary = after % period == 0
            boundary_sum[i] += float(column_sums[on_boundary].sum())
            boundary_n[i] += float(on_boundary.sum()) * steps.shape[0]
    if inside_n == 0 or inside_sum / inside_n < MIN_INSIDE_STEP_DN:
        return [float("nan")] * len(periods)
    inside_mean = inside_sum / inside_n
    return [float(bs / bn / inside_mean) if bn else float("nan") for bs, bn in zip(boundary_sum, boundary_n)]


def plane_blockiness(plane: np.ndarray, period: int = JPEG_BLOCK) -> float:
    """Block artefacts of one H x W plane: mean |step| across block boundaries / mean |step| inside.

    A step is the absolute difference of two neighbouring pixels, horizontally and vertically.
    Boundary steps are those between column (row) ``period * k - 1`` and ``period * k`` (``period`` in
    pixels, a multiple of 8); inside steps are those not on any 8 px (JPEG block) boundary, so a 16 px
    measurement is not diluted by the 8 px boundaries in between. ~1.0 for an image without blocks,
    > 1 for blocky. NaN when the plane has no boundary or is flat inside blocks.
    """
    return _block_ratios(plane, (period,))[0]


def _mean_finite(values: Iterable[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def _blockiness_planes(y: np.ndarray, cr: np.ndarray, cb: np.ndarray) -> dict[str, float]:
    chroma_ratios = [_block_ratios(p, (JPEG_BLOCK, CHROMA_420_BLOCK)) for p in (cr, cb)]
    return {
        "blockiness_luma": _block_ratios(y, (JPEG_BLOCK,))[0],
        "blockiness_chroma": _mean_finite(r[0] for r in chroma_ratios),
        "blockiness_chroma16": _mean_finite(r[1] for r in chroma_ratios),
    }


def blockiness(frame_bgr: np.ndarray) -> dict[str, float]:
    """JPEG/video block artefacts of a frame (ratios, ~1.0 without blocks; see :func:`plane_blockiness`).

    Returns:
        ``blockiness_luma`` (Y, 8 px grid), ``blockiness_chroma`` (Cr and Cb, 8 px grid, mean of the two)
        and ``blockiness_chroma16`` (Cr and Cb, 16 px grid: the chroma DCT blocks of 4:2:0 JPEG and
        video, which real night footage shows as blocky colour noise once brightened).
    """
    return _blockiness_planes(luminance(frame_bgr), *chroma(frame_bgr))


def _chroma_luma_noise_planes(sigma_y: float, cr: np.ndarray, cb: np.ndarray) -> float:
    if not np.isfinite(sigma_y) or sigma_y <= 0:
        return float("nan")
    return _mean_finite(plane_noise_sigma(p, skip_flat=True) for p in (cr, cb)) / sigma_y


def chroma_luma_noise(frame_bgr: np.ndarray) -> float:
    """Chroma-to-luma noise ratio: mean wavelet noise sigma of Cr and Cb / that of Y (dimensionless).

    The same estimator on every plane, :func:`plane_noise_sigma` with ``skip_flat=True``: 4:2:0 JPEG
    flattens most chroma blocks of a night frame, where the skimage estimator would give 0. NaN when Y
    shows no noise at all.
    """
    sigma_y = plane_noise_sigma(luminance(frame_bgr), skip_flat=True)
    return _chroma_luma_noise_planes(sigma_y, *chroma(frame_bgr))


def _colour_cast_planes(frame_bgr: np.ndarray, y: np.ndarray) -> dict[str, float]:
    lo, hi = MIDTONE_RANGE_DN
    mask = (y >= lo) & (y <= hi)
    midtone_fraction = float(mask.mean())
    if midtone_fraction < MIN_MIDTONE_FRACTION:
        mask = y >= np.percentile(y, CAST_FALLBACK_PERCENTILE)
    b, g, r = (float(frame_bgr[:, :, i][mask].mean(dtype=np.float64)) for i in range(3))
    if g <= 0:
        return {"cast_rg": float("nan"), "cast_bg": float("nan"), "midtone_fraction": midtone_fraction}
    return {"cast_rg": r / g, "cast_bg": b / g, "midtone_fraction": midtone_fraction}


def colour_cast(frame_bgr: np.ndarray) -> dict[str, float]:
    """Colour cast: R/G and B/G of the mean colour of the frame's mid-tone pixels.

    Mid-tones are pixels with Y in [30, 200] DN (away from black level and clipping). A night frame
    often has fewer than 1 % of those; then the brightest quarter (Y >= its 75th percentile) is used,
    which always holds the frame's content. NaN only when that sample has no green (an all-black frame).

    Returns:
        ``cast_rg``, ``cast_bg`` (ratios, 1.0 for neutral grey) and ``midtone_fraction`` (the fraction
        of pixels in the mid-tone range, 0..1; below 0.01 the fallback sample was used).
    """
    return _colour_cast_planes(frame_bgr, luminance(frame_bgr))


def frame_stats(frame_bgr: np.ndarray) -> dict[str, float]:
    """All realism statistics of one H x W x 3 uint8 BGR frame, keyed as :data:`STAT_KEYS` (see module)."""
    y = luminance(frame_bgr)
    cr, cb = _chroma_planes(frame_bgr, y)
    stats: dict[str, float] = {}
    stats.update(_luma_stats_planes(y))
    detail = _hh_detail(y)
    stats["noise_sigma"] = _mad_sigma(detail, 0.0)
    stats["noise_sigma_nonflat"] = _mad_sigma(detail, WAVELET_ZERO_TOL_DN)
    stats.update(_noise_slope_planes(y))
    stats.update(_blockiness_planes(y, cr, cb))
    stats["chroma_luma_noise"] = _chroma_luma_noise_planes(stats["noise_sigma_nonflat"], cr, cb)
    stats.update(_colour_cast_planes(frame_bgr, y))
    return {k: stats[k] for k in STAT_KEYS}


# --------------------------------------------------------------------------------------------------
# folders


#: Folder of a benchmark root that holds one sub-folder of frames per sequence (UAVDark135 layout A).
DATA_SEQ = "data_seq"


def _images_in(folder: Path) -> list[Path]:
    return sorted(
        (p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS),
        key=lambda p: p.name,
    )


def _allocate(counts: Sequence[int], total: int) -> list[int]:
    """Split ``total`` frames over sequences of ``counts`` frames as evenly as they allow (deterministic)."""
    quota = [0] * len(counts)
    active = [i for i, n in enumerate(counts) if n > 0]
    remaining = total
    while remaining > 0 and active:
        share = remaining // len(active)
        if share == 0:
            # Fewer frames left than sequences: one more each for evenly spaced sequences.
            for k in np.linspace(0, len(active) - 1, remaining).round().astype(int):
                quota[active[k]] += 1
            break
        still = []
        for i in active:
            take = min(share, counts[i] - quota[i])
            quota[i] += take
            remaining -= take
            if quota[i] < counts[i]:
                still.append(i)
        active = still
    return quota


def _evenly(items: Sequence[Path], count: int) -> list[Path]:
    if count >= len(items):
        return list(items)
    return [items[k] for k in np.linspace(0, len(items) - 1, count).round().astype(int)]


def sample_frames(
    source: str | os.PathLike | Sequence[str | os.PathLike], max_frames: int | None = None, stride: int = 1
) -> tuple[list[Path], str]:
    """The frame files :func:`folder_stats` measures, and the layout they were found in.

    Args:
        source: a folder holding image files directly (layout ``"frames"``), a benchmark root with
            ``data_seq/<seq>/*`` (layout ``"data_seq"``), or a list of image paths (layout ``"paths"``).
        max_frames: cap on the total; frames are then spread evenly over each sequence and, for a
            benchmark root, evenly over sequences (each gets the same share, as far as it has frames).
            None: all frames.
        stride: keep every ``stride``-th frame of each sequence (before ``max_frames``).

    Returns:
        ``(paths, layout)``: paths in sequence then frame-name order; the same call gives the same list.

    Raises:
        MissingDataError: the folder does not exist.
        DataFormatError: it holds no image (directly or under ``data_seq/<seq>/``).
        InputContractError: ``max_frames`` < 1 or ``stride`` < 1.
    """
    if stride < 1:
        raise InputContractError(f"stride: expected an integer >= 1, got {stride}")
    if max_frames is not None and max_frames < 1:
        raise InputContractError(f"max_frames: expected an integer >= 1 or None, got {max_frames}")
    if isinstance(source, (str, os.PathLike)):
        folder = Path(source)
        if not folder.is_dir():
            raise MissingDataError(f"{folder}: folder not found")
        if (folder / DATA_SEQ).is_dir():
            layout = "data_seq"
            sequences = [_images_in(d) for d in sorted((folder / DATA_SEQ).iterdir()) if d.is_dir()]
        else:
            layout = "frames"
            sequences = [_images_in(folder)]
    else:
        layout = "paths"
        sequences = [[Path(p) for p in source]]
    sequences = [s[::stride] for s in sequences if s]
    if not sequences:
        where = "given" if layout == "paths" else f"in {source}"
        raise DataFormatError(
            f"no images {where} (expected {', '.join(IMAGE_EXTENSIONS)} files directly in the folder "
            f"or a benchmark root with {DATA_SEQ}/<sequence>/)"
        )
    if max_frames is not None:
        quota = _allocate([len(s) for s in sequences], max_frames)
        sequences = [_evenly(s, q) for s, q in zip(sequences, quota)]
    return [p for s in sequences for p in s], layout


@dataclass(frozen=True)
class Spread:
    """One statistic over the frames of a folder: median, p10 and p90 (``np.percentile``, NaN frames
    left out; all NaN when no frame gave a value) and ``n``, the number of frames that gave one."""

    median: float
    p10: float
    p90: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> Spread:
        finite = np.asarray([v for v in values if np.isfinite(v)], np.float64)
        if finite.size == 0:
            return cls(float("nan"), float("nan"), float("nan"), 0)
        p10, median, p90 = np.percentile(finite, (LOW_PERCENTILE, 50.0, HIGH_PERCENTILE))
        return cls(float(median), float(p10), float(p90), int(finite.size))

    def cell(self) -> str:
        """``"median [p10, p90]"`` with 3 decimals, ``"-"`` when undefined."""
        if not np.isfinite(self.median):
            return "-"
        return f"{self.median:.{DECIMALS}f} [{self.p10:.{DECIMALS}f}, {self.p90:.{DECIMALS}f}]"

    def contains(self, value: float) -> bool | None:
        """Whether ``value`` lies in [p10, p90]; None when either is undefined."""
        if not (np.isfinite(value) and np.isfinite(self.p10)):
            return None
        return bool(self.p10 <= value <= self.p90)


@dataclass
class RealismSummary:
    """Realism statistics of one folder of frames.

    Attributes:
        folder: the folder measured (or a label for a list of paths).
        frames: frames measured.
        stats: per statistic (:data:`STAT_KEYS`, and with ``resize`` the same keys suffixed
            ``@WxH`` for the frames resized to W x H) its :class:`Spread` over frames.
        layout: ``"frames"``, ``"data_seq"`` or ``"paths"`` (see :func:`sample_frames`).
        resize: (width, height) of the common resolution, or None.
        skipped: files that could not be decoded (left out, logged).
        values: per statistic the per-frame values, in frame order (not in :meth:`to_dict`).
    """

    folder: str
    frames: int
    stats: dict[str, Spread]
    layout: str = "frames"
    resize: tuple[int, int] | None = None
    skipped: list[str] = field(default_factory=list)
    values: dict[str, list[float]] = field(default_factory=dict, repr=False)

    @property
    def name(self) -> str:
        """Short label: the folder's base name."""
        return Path(self.folder).name or self.folder

    def to_dict(self) -> dict:
        return {
            "folder": self.folder,
            "frames": self.frames,
            "layout": self.layout,
            "resize": list(self.resize) if self.resize else None,
            "skipped": list(self.skipped),
            "stats": {
                k: {"median": s.median, "p10": s.p10, "p90": s.p90, "n": s.n} for k, s in self.stats.items()
            },
        }


def resized_key(key: str, size: tuple[int, int]) -> str:
    """Key of statistic ``key`` measured at ``size`` = (width, height): ``"<key>@<W>x<H>"``."""
    return f"{key}@{size[0]}x{size[1]}"


def _check_resize(resize: Sequence[int] | None) -> tuple[int, int] | None:
    if resize is None:
        return None
    try:
        width, height = (int(v) for v in resize)
    except (TypeError, ValueError):
        raise InputContractError(f"resize: expected (width, height), got {resize!r}") from None
    if min(width, height) < NOISE_TILE:
        raise InputContractError(f"resize: expected sides of at least {NOISE_TILE} pixels, got {resize!r}")
    return width, height


def folder_stats(
    source: str | os.PathLike | Sequence[str | os.PathLike],
    max_frames: int | None = None,
    stride: int = 1,
    resize: tuple[int, int] | None = None,
    name: str | None = None,
) -> RealismSummary:
    """Realism statistics of a folder of frames: per statistic median, p10 and p90 over frames.

    Args:
        source: folder of frames, benchmark root (``data_seq/<seq>/*``) or list of image paths; see
            :func:`sample_frames`, which also explains ``max_frames`` and ``stride``.
        max_frames: cap on the frames measured (spread evenly; None: all).
        stride: every ``stride``-th frame of each sequence.
        resize: (width, height): also measure every frame resized to it (``cv2.INTER_AREA``), so that
            folders of different resolutions compare at a common scale; keys :func:`resized_key`.
        name: label of the summary (default: the folder, or the first path's folder for a list).

    Raises:
        MissingDataError, DataFormatError: the folder is missing, holds no image, or none decodes.
    """
    import cv2

    from nighttrack.io import read_image

    size = _check_resize(resize)
    paths, layout = sample_frames(source, max_frames=max_frames, stride=stride)
    if name is None:
        name = str(source) if layout != "paths" else f"{paths[0].parent} ({len(paths)} files)"
    values: dict[str, list[float]] = {}
    skipped: list[str] = []
    for path in paths:
        try:
            frame = read_image(path)
        except DataFormatError as exc:
            log.warning("%s; left out", exc)
            skipped.append(str(path))
            continue
        stats = frame_stats(frame)
        if size is not None:
            small = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
            stats.update({resized_key(k, size): v for k, v in frame_stats(small).items()})
        for key, value in stats.items():
            values.setdefault(key, []).append(value)
    if not values:
        raise DataFormatError(f"{name}: none of the {len(paths)} images could be decoded")
    return RealismSummary(
        folder=name,
        frames=len(paths) - len(skipped),
        stats={k: Spread.of(v) for k, v in values.items()},
        layout=layout,
        resize=size,
        skipped=skipped,
        values=values,
    )


# --------------------------------------------------------------------------------------------------
# comparison and report


@dataclass
class RealismComparison:
    """Whether each folder's median of each statistic lies inside the reference's p10-p90 range.

    Attributes:
        reference: the reference folder.
        folders: the compared folders, in order.
        inside: statistic -> folder -> True (inside), False (outside) or None (undefined: NaN).
    """

    reference: str
    folders: list[str]
    inside: dict[str, dict[str, bool | None]]

    def count(self, folder: str) -> tuple[int, int]:
        """(statistics inside, statistics defined) for ``folder``."""
        marks = [row[folder] for row in self.inside.values() if row.get(folder) is not None]
        return sum(marks), len(marks)

    def to_dict(self) -> dict:
        return {"reference": self.reference, "folders": list(self.folders), "inside": self.inside}


def compare(summaries: Sequence[RealismSummary], reference: RealismSummary) -> RealismComparison:
    """For each statistic of ``reference``, whether each summary's median lies in its [p10, p90]."""
    inside = {
        key: {s.folder: (ref.contains(s.stats[key].median) if key in s.stats else None) for s in summaries}
        for key, ref in reference.stats.items()
    }
    return RealismComparison(reference.folder, [s.folder for s in summaries], inside)


#: Marks of :func:`realism_table` cells against the reference range.
INSIDE_MARK, OUTSIDE_MARK = "in", "OUT"


def _labels(summaries: Sequence[RealismSummary]) -> list[str]:
    names = [s.name for s in summaries]
    # Two folders of the same base name (run1/frames, run2/frames) need the full path to tell apart.
    return [s.folder if names.count(n) > 1 else n for s, n in zip(summaries, names)]


def realism_table(summaries: Sequence[RealismSummary], reference: RealismSummary | None = None) -> str:
    """Text table: rows = statistics, columns = folders, cells ``"median [p10, p90]"`` (3 decimals).

    With ``reference`` its column comes last (headed ``ref: <name>``) and every other cell ends in
    ``in`` or ``OUT``: whether that median lies inside the reference's p10-p90 range.
    """
    columns = list(summaries) + ([reference] if reference is not None else [])
    labels = _labels(columns)
    if reference is not None:
        labels[-1] = f"ref: {labels[-1]}"
    comparison = compare(summaries, reference) if reference is not None else None
    keys = list(dict.fromkeys(k for s in columns for k in s.stats))
    rows = [["frames", *(str(s.frames) for s in columns)]]
    for key in keys:
        row = [key]
        for s in summaries:
            cell = s.stats[key].cell() if key in s.stats else "-"
            if comparison is not None and key in comparison.inside:
                mark = comparison.inside[key].get(s.folder)
                cell += "" if mark is None else f" {INSIDE_MARK if mark else OUTSIDE_MARK}"
            row.append(cell)
        if reference is not None:
            row.append(reference.stats[key].cell() if key in reference.stats else "-")
        rows.append(row)
    if comparison is not None:
        counts = [comparison.count(s.folder) for s in summaries]
        rows.append(["inside reference", *(f"{a}/{b}" for a, b in counts), "-"])
    title = "Realism statistics (median [p10, p90] over frames)"
    return text_table(["statistic", *labels], rows, title=title)


def realism_json(summaries: Sequence[RealismSummary], reference: RealismSummary | None = None) -> dict:
    """JSON-ready report: ``folders`` (each :meth:`RealismSummary.to_dict`), ``reference`` (the same or
    None) and ``inside`` (:meth:`RealismComparison.to_dict`'s ``inside``, or None). NaN stays NaN."""
    return {
        "folders": [s.to_dict() for s in summaries],
        "reference": reference.to_dict() if reference is not None else None,
        "inside": compare(summaries, reference).inside if reference is not None else None,
    }
