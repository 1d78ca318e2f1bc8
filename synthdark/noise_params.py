"""Sensor parameters of the SynthDark camera: the ranges (data, ``camera.yaml``) and one sampled camera.

:class:`CameraConfig` holds the constants and sampling ranges; :func:`sample_camera_params` draws one
camera (colour matrix, white balance, shot/read/row noise, bit depth, exposure gain) for a light level
from a :class:`numpy.random.Generator`, so the same seed gives the same camera.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
import yaml

from nighttrack.errors import ConfigError, InputContractError


@dataclass(frozen=True)
class CameraConfig:
    """Constants and sampling ranges of the camera model (see ``camera.yaml`` for each key's meaning)."""

    rgb2xyz: tuple[tuple[float, ...], ...]
    xyz2cam: tuple[tuple[tuple[float, ...], ...], ...]
    rgb_gain_inverse_mean: float
    rgb_gain_inverse_std: float
    red_gain_range: tuple[float, float]
    blue_gain_range: tuple[float, float]
    highlight_inflection: float
    gamma: float
    shot_range: tuple[float, float]
    shot_base_range: tuple[float, float]
    read_log_slope: float
    read_log_intercept: float
    read_log_std: float
    row_ratio_range: tuple[float, float]
    read_tukey_lambda_range: tuple[float, float] | None
    bit_depths: tuple[int, ...]
    exposure_target: float
    gain_max: float
    nr_luma_range: tuple[float, float] = (0.0, 0.0)
    nr_chroma_range: tuple[float, float] = (0.0, 0.0)
    sharpen_range: tuple[float, float] = (0.0, 0.0)
    video_quality_range: tuple[int, int] = (0, 0)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "camera config") -> CameraConfig:
        """Build from a mapping; unknown or missing keys raise :class:`ConfigError` naming them."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ConfigError(
                f"{source}: unknown key(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}"
            )
        optional = {f.name for f in fields(cls) if f.default is not MISSING}
        missing = sorted(names - set(data) - optional)
        if missing:
            raise ConfigError(f"{source}: missing key(s) {', '.join(missing)}")

        def tup(v: Any) -> Any:
            return tuple(tup(x) for x in v) if isinstance(v, list | tuple) else v

        try:
            values = {k: tup(v) for k, v in data.items()}
            cfg = cls(**values)
            np.asarray(cfg.rgb2xyz, dtype=np.float64).reshape(3, 3)
            np.asarray(cfg.xyz2cam, dtype=np.float64).reshape(-1, 3, 3)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{source}: bad value ({exc})") from exc
        return cfg


@lru_cache(maxsize=1)
def default_camera_config() -> CameraConfig:
    """The packaged ``camera.yaml``."""
    text = resources.files(__package__).joinpath("camera.yaml").read_text(encoding="utf-8")
    return CameraConfig.from_dict(yaml.safe_load(text), "synthdark/camera.yaml")


@dataclass(frozen=True)
class CameraParams:
    """One sampled camera at one light level.

    Attributes:
        rgb2cam: 3x3 linear sRGB -> camera RGB matrix (rows sum to 1).
        rgb_gain: digital gain (> 0) applied on processing, removed on unprocessing.
        red_gain, blue_gain: white-balance gains of the camera's red and blue channels.
        light: scene light as a fraction of daylight, in (0, 1].
        gain: analogue (ISO) gain applied to the exposed signal, >= 1.
        shot: shot-noise parameter: variance = shot * signal (raw units, white level 1).
        read: read-noise variance (raw units squared).
        row: row-noise standard deviation (raw units), one offset per sensor row.
        bits: ADC bit depth (quantisation step 1 / (2**bits - 1)).
        shot_model: ``"poisson"`` (exact scaled Poisson) or ``"gaussian"`` (heteroscedastic Gaussian).
        jpeg_quality: JPEG quality of the noisy output (0 = no JPEG), 1..100.
        read_lambda: Tukey-lambda shape of the read noise (same variance ``read``); None = Gaussian.
        nr_luma: luma noise reduction, bilateral range sigma in units of the measured noise sigma (0 = off).
        nr_chroma: chroma noise reduction, Gaussian sigma in pixels of the 4:2:0 chroma grid (0 = off).
        sharpen: unsharp-mask amount on luma (0 = off).
        video_quality: JPEG quality of the video-like 4:2:0 block coding, 1..100 (0 = off).
    """

    rgb2cam: tuple[tuple[float, ...], ...]
    rgb_gain: float
    red_gain: float
    blue_gain: float
    light: float
    gain: float
    shot: float
    read: float
    row: float
    bits: int
    shot_model: str = "poisson"
    jpeg_quality: int = 0
    read_lambda: float | None = None
    nr_luma: float = 0.0
    nr_chroma: float = 0.0
    sharpen: float = 0.0
    video_quality: int = 0

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values (for manifests)."""
        d = asdict(self)
        d["rgb2cam"] = [list(r) for r in self.rgb2cam]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CameraParams:
        """Inverse of :meth:`to_dict`."""
        d = dict(data)
        d["rgb2cam"] = tuple(tuple(float(x) for x in r) for r in d["rgb2cam"])
        return cls(**d)

    def with_noise(self, shot: float, read: float, row: float = 0.0) -> CameraParams:
        """A copy with other noise levels (for tests and pairs)."""
        d = asdict(self)
        d.update(shot=float(shot), read=float(read), row=float(row))
        return CameraParams(**d)


def exposure_gain(light: float, config: CameraConfig | None = None) -> float:
    """Analogue gain the camera applies at ``light`` (fraction of daylight): clip(target / light, 1, max)."""
    cfg = config or default_camera_config()
    return float(min(max(cfg.exposure_target / light, 1.0), cfg.gain_max))


def read_variance(shot: float, rng: np.random.Generator | None, config: CameraConfig | None = None) -> float:
    """Read-noise variance from Brooks et al.'s log-linear relation (``rng=None``: the line itself)."""
    cfg = config or default_camera_config()
    log_read = cfg.read_log_slope * math.log(shot) + cfg.read_log_intercept
    if rng is not None:
        log_read += cfg.read_log_std * float(rng.standard_normal())
    return float(math.exp(log_read))


def sample_camera_params(
    rng: np.random.Generator,
    light: float,
    config: CameraConfig | None = None,
    shot_model: str = "poisson",
    jpeg_quality: int = 0,
) -> CameraParams:
    """Draw one camera at ``light`` (fraction of daylight, in (0, 1]) from ``rng``.

    The shot parameter is ``shot_base * gain`` clipped to ``shot_range``; the read variance follows the
    log-linear shot/read relation; the row-noise sigma is a drawn fraction of the read sigma.
    """
    cfg = config or default_camera_config()
    if not (0.0 < float(light) <= 1.0):
        raise InputContractError(f"light: expected a fraction of daylight in (0, 1], got {light!r}")
    if shot_model not in ("poisson", "gaussian"):
        raise InputContractError(f"shot_model: expected 'poisson' or 'gaussian', got {shot_model!r}")
    cams = np.asarray(cfg.xyz2cam, dtype=np.float64)
    weights = rng.uniform(1e-8, 1.0, size=len(cams))
    xyz2cam = np.tensordot(weights / weights.sum(), cams, axes=1)
    rgb2cam = xyz2cam @ np.asarray(cfg.rgb2xyz, dtype=np.float64)
    rgb2cam = rgb2cam / rgb2cam.sum(axis=1, keepdims=True)
    rgb_gain = 1.0 / max(rng.normal(cfg.rgb_gain_inverse_mean, cfg.rgb_gain_inverse_std), 0.3)
    red = rng.uniform(*cfg.red_gain_range)
    blue = rng.uniform(*cfg.blue_gain_range)
    gain = exposure_gain(light, cfg)
    lo, hi = cfg.shot_base_range
    shot_base = math.exp(rng.uniform(math.log(lo), math.log(hi)))
    shot = float(np.clip(shot_base * gain, *cfg.shot_range))
    read = read_variance(shot, rng, cfg)
    row = rng.uniform(*cfg.row_ratio_range) * math.sqrt(read)
    bits = int(cfg.bit_depths[int(rng.integers(len(cfg.bit_depths)))])
    # the camera's processing after the sensor
    nr_luma = float(rng.uniform(*cfg.nr_luma_range))
    nr_chroma = float(rng.uniform(*cfg.nr_chroma_range))
    sharpen = float(rng.uniform(*cfg.sharpen_range))
    lo_q, hi_q = cfg.video_quality_range
    video_quality = int(rng.integers(lo_q, hi_q + 1)) if hi_q > 0 else 0
    read_lambda = None
    if cfg.read_tukey_lambda_range is not None:  # drawn last, only when enabled: other draws stay the same
        read_lambda = float(rng.uniform(*cfg.read_tukey_lambda_range))
    return CameraParams(
        rgb2cam=tuple(tuple(float(x) for x in r) for r in rgb2cam),
        rgb_gain=float(rgb_gain),
        red_gain=float(red),
        blue_gain=float(blue),
        light=float(light),
        gain=gain,
        shot=shot,
        read=read,
        row=float(row),
        bits=bits,
        shot_model=shot_model,
        jpeg_quality=int(jpeg_quality),
        read_lambda=read_lambda,
        nr_luma=nr_luma,
        nr_chroma=nr_chroma,
        sharpen=sharpen,
        video_quality=video_quality,
    )
