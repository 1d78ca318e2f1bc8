"""The SynthDark camera: clean sRGB -> raw Bayer -> exposed, noisy raw -> night sRGB.

Unprocessing and processing follow Brooks et al. (CVPR 2019, "Unprocessing Images for Learned Raw
Denoising"): inverse tone curve (smoothstep), inverse gamma, inverse colour correction, inverse white
balance and digital gain with highlight preservation, RGGB mosaic; and back. The noise terms follow
Wei et al. (CVPR 2020, "A Physics-based Noise Formation Model for Extreme Low-light Raw Denoising"):
Poisson shot noise, Gaussian read noise, row (banding) noise and ADC quantisation; the shot/read levels
come from the log-linear relation of Brooks et al. (see :mod:`.noise_params`).

Everything is vectorised: the sRGB <-> linear curves are lookup tables, the colour matrices go through
``cv2.transform`` and the demosaic is OpenCV's bilinear one. Raw images are H x W float32 RGGB mosaics
with black level 0 and white level 1; colour images are H x W x 3 **BGR** uint8 (OpenCV order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from nighttrack.checks import check_frame
from nighttrack.errors import InputContractError

from .noise_params import CameraConfig, CameraParams, default_camera_config, sample_camera_params

#: Processing quantises linear values to this many levels before the output lookup table.
_LUT_LEVELS = 65535


def smoothstep(x: np.ndarray) -> np.ndarray:
    """The global tone curve of Brooks et al., 3x^2 - 2x^3, on values in [0, 1]."""
    return 3.0 * x * x - 2.0 * x * x * x


def inverse_smoothstep(y: np.ndarray) -> np.ndarray:
    """Inverse of :func:`smoothstep` on [0, 1]: 0.5 - sin(asin(1 - 2y) / 3)."""
    y = np.clip(y, 0.0, 1.0)
    return 0.5 - np.sin(np.arcsin(1.0 - 2.0 * y) / 3.0)


@lru_cache(maxsize=8)
def srgb_to_linear_lut(gamma: float) -> np.ndarray:
    """256-entry float32 table: 8-bit display value -> linear value (inverse tone, then inverse gamma)."""
    y = np.arange(256, dtype=np.float64) / 255.0
    return np.maximum(inverse_smoothstep(y), 1e-8) ** gamma


@lru_cache(maxsize=8)
def linear_to_srgb_lut(gamma: float) -> np.ndarray:
    """(_LUT_LEVELS + 1)-entry uint8 table: quantised linear value -> 8-bit display value."""
    x = np.arange(_LUT_LEVELS + 1, dtype=np.float64) / _LUT_LEVELS
    y = smoothstep(np.maximum(x, 1e-8) ** (1.0 / gamma))
    return np.clip(np.round(y * 255.0), 0, 255).astype(np.uint8)


def mosaic(rgb: np.ndarray) -> np.ndarray:
    """RGGB Bayer mosaic of an H x W x 3 **RGB** float image -> H x W float32."""
    out = np.empty(rgb.shape[:2], dtype=np.float32)
    out[0::2, 0::2] = rgb[0::2, 0::2, 0]
    out[0::2, 1::2] = rgb[0::2, 1::2, 1]
    out[1::2, 0::2] = rgb[1::2, 0::2, 1]
    out[1::2, 1::2] = rgb[1::2, 1::2, 2]
    return out


def bayer_pattern(shape: tuple[int, int], r: float, g: float, b: float) -> np.ndarray:
    """H x W float32 map holding ``r``/``g``/``b`` at the R, G and B sites of an RGGB mosaic."""
    out = np.full(shape, g, dtype=np.float32)
    out[0::2, 0::2] = r
    out[1::2, 1::2] = b
    return out


def demosaic(bayer: np.ndarray) -> np.ndarray:
    """Edge-aware demosaic of an RGGB H x W mosaic -> H x W x 3 **RGB** uint16 (linear, 65535 = white).

    Float input in [0, 1] is quantised to 16 bits first (below any sensor's ADC step); uint16 is used as is.
    """
    if bayer.dtype != np.uint16:
        bayer = (np.clip(bayer, 0.0, 1.0) * _LUT_LEVELS + 0.5).astype(np.uint16)
    # OpenCV names Bayer patterns by the second row's second and third pixels: RGGB is "BG".
    return cv2.cvtColor(bayer, cv2.COLOR_BayerBG2RGB_EA)


def standard_normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """float32 N(0, 1) samples of ``shape``, seeded from ``rng`` (torch's sampler: ~2.5x numpy's speed).

    Deterministic for a given ``rng`` state and torch version.
    """
    import torch

    gen = torch.Generator().manual_seed(int(rng.integers(0, 2**63 - 1)))
    return torch.randn(tuple(shape), generator=gen, dtype=torch.float32).numpy()


def tukey_lambda_variance(lam: float) -> float:
    """Variance of the standard Tukey-lambda distribution with shape ``lam`` (> -1/2)."""
    if abs(lam) < 1e-6:
        return math.pi**2 / 3.0  # the logistic distribution
    log_ratio = 2.0 * math.lgamma(lam + 1.0) - math.lgamma(2.0 * lam + 2.0)
    return 2.0 / lam**2 * (1.0 / (1.0 + 2.0 * lam) - math.exp(log_ratio))


def tukey_lambda(rng: np.random.Generator, shape: tuple[int, ...], lam: float) -> np.ndarray:
    """float32 Tukey-lambda samples of unit variance (inverse CDF of uniforms), shape ``lam`` > -1/2."""
    if lam <= -0.5:
        raise InputContractError(f"read_lambda: expected > -0.5 (finite variance), got {lam}")
    u = rng.random(shape)
    u = np.clip(u, 1e-12, 1.0 - 1e-12)
    if abs(lam) < 1e-6:
        q = np.log(u / (1.0 - u))
    else:
        q = (u**lam - (1.0 - u) ** lam) / lam
    return (q / math.sqrt(tukey_lambda_variance(lam))).astype(np.float32)


def _read_noise(rng: np.random.Generator, shape: tuple[int, ...], params: CameraParams) -> np.ndarray:
    if params.read_lambda is None:
        return standard_normal(rng, shape)
    return tukey_lambda(rng, shape, params.read_lambda)


def quantise(raw: np.ndarray, bits: int) -> np.ndarray:
    """Round raw values (white level 1) to the ``bits``-bit ADC grid (quantisation noise of Wei et al.)."""
    levels = float(2**bits - 1)
    return np.round(raw * np.float32(levels)) * np.float32(1.0 / levels)


def add_noise(
    raw: np.ndarray,
    params: CameraParams,
    rng: np.random.Generator,
    quantize: bool = True,
) -> np.ndarray:
    """Add sensor noise to an exposed raw image (any shape, last two axes rows x columns; float).

    Shot noise: ``shot * Poisson(raw / shot)`` (``shot_model='poisson'``) or ``raw + N(0, shot * raw)``
    (``'gaussian'``, Brooks et al.'s approximation, faster); read noise ``N(0, read)``; row noise one
    ``N(0, row^2)`` offset per row; then rounding to the ADC grid of ``params.bits`` bits. With
    ``params.read_lambda`` set, the read noise is Tukey-lambda of the same variance (Wei et al.).
    Expected variance: ``shot * raw + read + row^2 (+ step^2 / 12)``. Values are not clipped (a real sensor
    keeps negative readings above its black level).
    """
    x = np.maximum(raw, 0.0).astype(np.float32, copy=False)
    if params.shot_model == "poisson":
        if params.shot > 0:
            noisy = rng.poisson(x.astype(np.float64) / params.shot).astype(np.float32)
            noisy *= np.float32(params.shot)
        else:
            noisy = x.copy()
        if params.read > 0:
            noisy += np.float32(math.sqrt(params.read)) * _read_noise(rng, x.shape, params)
    elif params.read_lambda is None:  # one Gaussian draw carries shot and read variance together
        std = np.sqrt(x * np.float32(params.shot) + np.float32(params.read))
        noisy = x + std * standard_normal(rng, x.shape)
    else:
        noisy = x + np.sqrt(x * np.float32(params.shot)) * standard_normal(rng, x.shape)
        noisy += np.float32(math.sqrt(params.read)) * _read_noise(rng, x.shape, params)
    if params.row > 0:
        rows = standard_normal(rng, x.shape[:-1] + (1,))
        noisy += np.float32(params.row) * rows
    if quantize:
        noisy = quantise(noisy, params.bits)
    return noisy


@dataclass
class NightFrame:
    """What :func:`simulate_night` returns; all images H x W x 3 uint8 BGR.

    Attributes:
        noisy: the night frame as the camera records it (noise, 8 bits, optional JPEG).
        clean_night: the same exposure and processing without noise (the denoising target).
        day: the daylight original (the input).
        params: the camera that took it.
    """

    noisy: np.ndarray
    clean_night: np.ndarray
    day: np.ndarray
    params: CameraParams


class CameraModel:
    """One camera: unprocess a clean sRGB frame, expose it at a light level, add noise, process it back.

    Args:
        params: the sampled camera (see :func:`.noise_params.sample_camera_params`).
        config: model constants (gamma, highlight inflection); the packaged ``camera.yaml`` by default.
    """

    def __init__(self, params: CameraParams, config: CameraConfig | None = None):
        self.params = params
        self.config = config or default_camera_config()
        rgb2cam = np.asarray(params.rgb2cam, dtype=np.float64)
        # BGR input -> camera RGB: swap the matrix columns instead of the image channels.
        self._bgr2cam = np.ascontiguousarray(rgb2cam[:, ::-1], dtype=np.float32)
        # camera RGB -> BGR output: invert, then reverse the rows.
        self._cam2bgr = np.ascontiguousarray(np.linalg.inv(rgb2cam)[::-1, :], dtype=np.float32)
        p = params
        self._inv_gains = np.array(
            [1.0 / (p.red_gain * p.rgb_gain), 1.0 / p.rgb_gain, 1.0 / (p.blue_gain * p.rgb_gain)],
            dtype=np.float32,
        )
        self._bgr2cam_gained = np.ascontiguousarray(self._inv_gains[:, None] * self._bgr2cam)
        self._bgr2gray = np.ascontiguousarray(self._bgr2cam.mean(axis=0, keepdims=True))
        self._to_linear = srgb_to_linear_lut(self.config.gamma).astype(np.float32)
        self._gains_shape: tuple[int, ...] = ()
        self._gains = np.empty(0, dtype=np.float32)
        self._to_srgb = linear_to_srgb_lut(self.config.gamma)

    @property
    def exposure(self) -> float:
        """Signal scale of the night exposure: light x analogue gain."""
        return self.params.light * self.params.gain

    def unprocess(self, image_bgr: np.ndarray) -> np.ndarray:
        """H x W x 3 uint8 BGR -> H x W float32 RGGB raw at daylight exposure, in [0, 1]."""
        check_frame(image_bgr, "image_bgr")
        lin = cv2.LUT(image_bgr, self._to_linear)  # H x W x 3 linear BGR
        cam = cv2.transform(lin, self._bgr2cam_gained)  # camera RGB with the inverse gains applied
        inflection = self.config.highlight_inflection
        gray = cv2.transform(lin, self._bgr2gray)  # H x W (OpenCV drops the single channel axis)
        gray = gray.reshape(image_bgr.shape[:2])
        hi = gray > inflection
        if hi.any():  # highlights: fade the inverse gains to 1 so that saturated colours stay neutral
            mask = np.square((gray[hi] - inflection) / (1.0 - inflection))[:, None]
            safe = np.maximum(mask + (1.0 - mask) * self._inv_gains, self._inv_gains)
            cam[hi] = cam[hi] / self._inv_gains * safe
        return np.clip(mosaic(cam), 0.0, 1.0)

    def expose(self, raw: np.ndarray, illumination: np.ndarray | float = 1.0) -> np.ndarray:
        """Scale a daylight raw to the night exposure; ``illumination`` multiplies the light.

        ``illumination`` is a scalar, an H x W map (white light) or an H x W x 3 **RGB** map (coloured
        lamps: each Bayer site takes its own channel).
        """
        light = np.asarray(illumination, dtype=np.float32)
        if light.ndim == 3:
            light = mosaic(light)
        return raw * (np.float32(self.exposure) * light)

    def process(self, raw: np.ndarray) -> np.ndarray:
        """H x W RGGB raw (white level 1) -> H x W x 3 uint8 BGR: gains, demosaic, colour, gamma, tone."""
        if raw.ndim != 2 or min(raw.shape) < 3:
            raise InputContractError(
                f"raw: expected an H x W mosaic of at least 3 x 3, got shape {raw.shape}"
            )
        if raw.shape != self._gains_shape:
            p = self.params
            scale = _LUT_LEVELS * p.rgb_gain
            self._gains = bayer_pattern(raw.shape, p.red_gain * scale, scale, p.blue_gain * scale)
            self._gains_shape = raw.shape
        q = np.clip(raw * self._gains + 0.5, 0.0, _LUT_LEVELS).astype(np.uint16)
        bgr = cv2.transform(demosaic(q), self._cam2bgr)  # uint16 output saturates to [0, 65535]
        return np.take(self._to_srgb, bgr)

    def simulate(
        self,
        image_bgr: np.ndarray,
        rng: np.random.Generator,
        illumination: np.ndarray | float = 1.0,
        clean: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Night version of ``image_bgr``: (noisy BGR uint8, noise-free BGR uint8 or None)."""
        raw = self.expose(self.unprocess(image_bgr), illumination)
        noisy = self.finish(self.process(add_noise(raw, self.params, rng)))
        if self.params.jpeg_quality:
            noisy = jpeg_roundtrip(noisy, self.params.jpeg_quality)
        return noisy, (self.finish(self.process(raw), noisy=False) if clean else None)

    def finish(
        self, image_bgr: np.ndarray, noisy: bool = True, noise_from: np.ndarray | None = None
    ) -> np.ndarray:
        """The camera's processing after the sensor (:func:`camera_pipeline`) with this camera's settings."""
        return camera_pipeline(image_bgr, self.params, noisy, noise_from)


def jpeg_roundtrip(image_bgr: np.ndarray, quality: int) -> np.ndarray:
    """Encode and decode ``image_bgr`` as JPEG at ``quality`` (1..100), 4:2:0 chroma as cameras write it."""
    if not 1 <= int(quality) <= 100:
        raise InputContractError(f"jpeg_quality: expected 1..100 (0 = off), got {quality}")
    return cv2.imdecode(encode_jpeg(image_bgr, quality), cv2.IMREAD_COLOR)


def encode_jpeg(image_bgr: np.ndarray, quality: int) -> np.ndarray:
    """JPEG bytes of ``image_bgr`` at ``quality`` with 4:2:0 chroma subsampling (set explicitly)."""
    flags = [
        cv2.IMWRITE_JPEG_QUALITY,
        int(quality),
        cv2.IMWRITE_JPEG_SAMPLING_FACTOR,
        cv2.IMWRITE_JPEG_SAMPLING_FACTOR_420,
    ]
    ok, buf = cv2.imencode(".jpg", image_bgr, flags)
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 BGR image
        raise InputContractError(f"JPEG encoding failed for an image of shape {image_bgr.shape}")
    return buf


def noise_level(plane: np.ndarray) -> float:
    """Robust noise sigma (same units as ``plane``) from the finest Haar diagonal detail (Donoho's MAD).

    ``plane`` is H x W; values are taken as float. A camera's noise reduction knows its gain; this is how
    the simulated one learns the noise it must remove, from the frame itself.
    """
    p = plane[: plane.shape[0] // 2 * 2, : plane.shape[1] // 2 * 2].astype(np.float32)
    hh = (p[0::2, 0::2] - p[0::2, 1::2] - p[1::2, 0::2] + p[1::2, 1::2]) * 0.5
    return float(np.median(np.abs(hh)) / _MAD_TO_SIGMA)


#: median |N(0, 1)|: converts a median absolute deviation into a Gaussian sigma.
_MAD_TO_SIGMA = 0.6745


#: The clean targets a noise-free exposure can be finished to (:func:`camera_pipeline`): ``exposure``
#: (``noisy=False``: sharpened only) and ``camera`` (``noise_from``: the noisy frame's own processing).
CLEAN_TARGETS = ("exposure", "camera")


def camera_pipeline(
    image_bgr: np.ndarray, params: CameraParams, noisy: bool = True, noise_from: np.ndarray | None = None
) -> np.ndarray:
    """The camera's processing after the sensor: noise reduction, sharpening, 4:2:0 video block coding.

    On YCrCb of the processed 8-bit frame (what a camera's ISP and encoder work on):

    1. luma noise reduction: a bilateral filter whose range sigma is ``params.nr_luma`` times the noise
       sigma measured on the frame (fine grain goes, edges stay);
    2. chroma noise reduction: chroma at half resolution (4:2:0), blurred with sigma ``params.nr_chroma``
       pixels of that grid (what leaves the blotchy colour noise of real night video);
    3. unsharp masking of luma by ``params.sharpen`` (sigma 1 px);
    4. block coding: a JPEG round trip at ``params.video_quality`` with 4:2:0 chroma, the intra coding of
       the video the frames were cut from (0 = off).

    ``noisy=False`` is the same camera on a noise-free exposure (the clean target): the same filters,
    which adapt to the (near zero) noise they measure, and no block coding (its artefacts are not part
    of the clean target).

    ``noise_from`` (the processed *noisy* render of the same exposure, same shape) is the ``camera``
    clean target instead: the filters take their strength from that frame's noise, as the camera did
    for the stored frame, and the block coding is applied. The output is what the camera would have
    written had the sensor added no noise: the stored frame's smoothing and coding kept, only the noise
    gone (what a denoiser can remove; :func:`camera_pipeline` with ``noisy=False`` also asks it to undo
    the camera's noise reduction and coding). Input and output H x W x 3 uint8 BGR.
    """
    p = params
    if not (p.nr_luma or p.nr_chroma or p.sharpen or p.video_quality):
        return image_bgr
    ycc = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2YCrCb)
    if noise_from is not None and noise_from.shape != image_bgr.shape:
        raise InputContractError(f"noise_from: expected the shape {image_bgr.shape}, got {noise_from.shape}")
    ref = ycc if noise_from is None else cv2.cvtColor(noise_from, cv2.COLOR_BGR2YCrCb)
    y = ycc[..., 0]
    if p.nr_luma > 0:
        sigma = max(noise_level(ref[..., 0]), 0.5)
        y = cv2.bilateralFilter(y, _NR_DIAMETER, p.nr_luma * sigma, _NR_SPACE_SIGMA)
    if p.sharpen > 0:
        blur = cv2.GaussianBlur(y, (0, 0), 1.0)
        y = cv2.addWeighted(y, 1.0 + p.sharpen, blur, -p.sharpen, 0.0)
    h, w = y.shape
    chroma = ycc[..., 1:]
    if p.nr_chroma > 0:
        half = cv2.resize(chroma, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
        # stronger where the colour noise is stronger (a camera's chroma filter follows its gain)
        half_ref = half
        if noise_from is not None:
            half_ref = cv2.resize(ref[..., 1:], (w // 2, h // 2), interpolation=cv2.INTER_AREA)
        noise = max(noise_level(half_ref[..., 0]), noise_level(half_ref[..., 1]))
        half = cv2.GaussianBlur(half, (0, 0), p.nr_chroma * (1.0 + noise / _CHROMA_NOISE_UNIT))
        chroma = cv2.resize(half, (w, h), interpolation=cv2.INTER_LINEAR)
        # shadows lose their colour (chroma suppression near black): dark noise turns grey, not magenta
        keep = np.minimum(ycc[..., 0].astype(np.float32) / _CHROMA_KNEE, 1.0)[:, :, None]
        chroma = (_CHROMA_ZERO + (chroma.astype(np.float32) - _CHROMA_ZERO) * keep + 0.5).astype(np.uint8)
    out = cv2.cvtColor(np.dstack([y, chroma]), cv2.COLOR_YCrCb2BGR)
    if (noisy or noise_from is not None) and p.video_quality:
        out = jpeg_roundtrip(out, p.video_quality)
    return out


#: Neighbourhood (pixels) and spatial sigma of the luma noise reduction's bilateral filter.
_NR_DIAMETER = 7
_NR_SPACE_SIGMA = 2.0
#: Chroma noise (DN) per unit of extra chroma blur; luma (DN) below which chroma fades to grey; the
#: chroma value of grey in 8-bit YCrCb.
_CHROMA_NOISE_UNIT = 2.0
_CHROMA_KNEE = 12.0
_CHROMA_ZERO = 128.0


def simulate_night(
    image_bgr: np.ndarray,
    light: float,
    rng: np.random.Generator,
    params: CameraParams | None = None,
) -> NightFrame:
    """Turn a clean daylight frame into a night frame at ``light`` times daylight.

    Args:
        image_bgr: H x W x 3 uint8 BGR daylight frame.
        light: scene light as a fraction of daylight, in (0, 1] (e.g. 1/4 to 1/200).
        rng: the random generator; the same state gives byte-identical output.
        params: the camera; drawn from ``rng`` for ``light`` when None (if given, its own ``light`` is
            replaced by ``light``).

    Returns:
        :class:`NightFrame` with ``noisy``, ``clean_night``, ``day`` (all BGR uint8) and ``params``.
    """
    if params is None:
        params = sample_camera_params(rng, light)
    elif params.light != light:
        params = CameraParams(**{**params.__dict__, "light": float(light)})
    noisy, clean = CameraModel(params).simulate(image_bgr, rng)
    return NightFrame(noisy=noisy, clean_night=clean, day=image_bgr, params=params)
