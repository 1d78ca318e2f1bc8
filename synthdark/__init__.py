"""SynthDark: a physically based low-light camera model, a night benchmark generator and training pairs.

Public API (imports are lazy: ``import nighttrack.synthdark`` loads nothing heavy):

* :func:`simulate_night`, :class:`CameraModel`, :class:`NightFrame`, :func:`sample_camera_params`
* :func:`generate_benchmark`, :func:`default_benchmark`, :func:`load_preset`, :func:`brightness_range`
* :func:`generate_pairs`, :func:`read_pairs`
* :func:`read_sidd_medium`, :func:`read_sidd_blocks`
* :func:`split_of`, :func:`require_split`, :func:`split_roles` (what each seed is for: ``splits.json``)
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "CameraModel": "camera",
    "NightFrame": "camera",
    "simulate_night": "camera",
    "add_noise": "camera",
    "CameraParams": "noise_params",
    "sample_camera_params": "noise_params",
    "generate_benchmark": "generate",
    "default_benchmark": "generate",
    "Preset": "presets",
    "load_preset": "presets",
    "brightness_range": "presets",
    "generate_pairs": "pairs",
    "read_pairs": "pairs",
    "read_sidd_medium": "sidd",
    "read_sidd_blocks": "sidd",
    "split_of": "splits",
    "require_split": "splits",
    "split_roles": "splits",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
