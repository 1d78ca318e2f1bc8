"""Typed generation presets of the SynthDark benchmark (data: ``presets.yaml``).

``presets.yaml`` holds ``defaults`` (every field of :class:`Preset`, each commented there) and small
overrides per preset (``mini``, ``full``); ``attributes`` (the flag thresholds and the NaN rule) and
``brightness`` (the documented brightness range). Unknown keys raise :class:`ConfigError`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from functools import lru_cache
from importlib import resources
from typing import Any

import yaml

from nighttrack.errors import ConfigError, UnknownNameError

Range = tuple[float, float]

#: Sections of presets.yaml that are not presets.
_SECTIONS = ("defaults", "attributes", "brightness")


@dataclass(frozen=True)
class Preset:
    """One generation preset; the meaning and unit of each field is commented in ``presets.yaml``."""

    sequences: int
    frames: int
    frames_range: tuple[int, int] | None
    frames_log_normal: Range | None
    size: tuple[int, int]
    light_range: Range
    shot_model: str
    jpeg_quality: int
    world_scale: float
    target_side: Range
    target_side_small: Range
    speed: Range
    fast_speed: Range
    fast_bursts: tuple[int, int]
    burst_frames: float
    scale_change: float
    still_aspect_change: float
    still_rotation_deg: float
    vc_aspect_change: Range
    vc_rotation_deg: Range
    zoom_change: float
    camera_follow: float
    camera_follow_fast: float
    camera_jitter: float
    camera_rotation_deg: float
    distractors: tuple[int, int]
    occluders: tuple[int, int]
    occlusion_time: Range
    full_occlusion: float
    full_occluder_size: Range
    partial_occluder_size: Range
    lamps: tuple[int, int]
    lamp_sigma: Range
    pool_gain: Range
    ramp: float
    ramp_dim: Range
    ramp_bright: Range
    flicker: float
    flicker_period: Range
    scenery_lamps: tuple[int, int]
    scenery_lamp_gain: Range
    lamp_near_path: float
    ambient_level: Range
    ambient_colour: tuple[float, float, float]
    lamp_colours: dict[str, list[float]]
    lamp_palette: dict[str, float]
    dominant_lamp: float
    lamp_heads: float
    lamp_head_sigma: float
    lamp_head_gain: Range
    oblique: float
    oblique_squeeze: Range
    challenges: dict[str, float]

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str) -> Preset:
        """Build from a mapping; unknown or missing keys and bad values raise :class:`ConfigError`."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ConfigError(f"{source}: unknown key(s) {', '.join(unknown)}")
        missing = sorted(names - set(data))
        if missing:
            raise ConfigError(f"{source}: missing key(s) {', '.join(missing)}")
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        preset = cls(**values)
        if preset.shot_model not in ("poisson", "gaussian"):
            raise ConfigError(f"{source}: shot_model must be poisson or gaussian, got {preset.shot_model!r}")
        if set(preset.challenges) != {"VC", "FM", "LR", "OCC", "IV"}:
            raise ConfigError(
                f"{source}: challenges must give VC, FM, LR, OCC and IV, got {preset.challenges}"
            )
        if set(preset.lamp_palette) - set(preset.lamp_colours) or not preset.lamp_palette:
            raise ConfigError(
                f"{source}: lamp_palette names {sorted(preset.lamp_palette)} must be among lamp_colours "
                f"{sorted(preset.lamp_colours)}"
            )
        w, h = preset.size
        if w < 16 or h < 16 or w % 2 or h % 2:
            raise ConfigError(f"{source}: size must be even and at least 16 x 16, got {w} x {h}")
        return preset

    def replace(self, **changes: Any) -> Preset:
        """A copy with some fields changed (validated again)."""
        return Preset.from_dict({**self.to_dict(), **changes}, "preset override")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (for the manifest)."""
        return {
            k: list(v) if isinstance(v, tuple) else (dict(v) if isinstance(v, dict) else v)
            for k, v in dataclasses.asdict(self).items()
        }


@lru_cache(maxsize=1)
def raw_presets() -> dict[str, Any]:
    """The parsed ``presets.yaml``."""
    text = resources.files(__package__).joinpath("presets.yaml").read_text(encoding="utf-8")
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def preset_names() -> list[str]:
    """Names of the generation presets (``mini``, ``full``)."""
    return [k for k in raw_presets() if k not in _SECTIONS]


def load_preset(name: str) -> Preset:
    """Preset ``name``: the defaults with its overrides; raises :class:`UnknownNameError` listing them."""
    raw = raw_presets()
    if name not in preset_names():
        raise UnknownNameError("SynthDark preset", name, preset_names())
    return Preset.from_dict({**raw["defaults"], **(raw[name] or {})}, f"synthdark/presets.yaml: {name}")


def attribute_rules() -> dict[str, Any]:
    """The attribute thresholds and the NaN rule (``presets.yaml``, section ``attributes``)."""
    return dict(raw_presets()["attributes"])


def brightness_range(light: float) -> tuple[float, float]:
    """Documented (low, high) mean 8-bit brightness of night frames at ``light`` (``presets.yaml``)."""
    from .noise_params import default_camera_config, exposure_gain

    cfg = default_camera_config()
    b = raw_presets()["brightness"]
    r = (light * exposure_gain(light, cfg) / cfg.exposure_target) ** (1.0 / cfg.gamma)
    return float(b["low"] * r), float(b["high"] * r + b["noise_margin"])
