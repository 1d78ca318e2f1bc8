"""Typed hyperparameter presets, read from the YAML files in ``presets/`` (package data).

Each tracker family has one file (its table row's ``presets``) with ``variants``; each variant has a
``model`` (architecture,
:class:`~nighttrack.trackers.models.ModelConfig`), a ``track`` block (test-time hyperparameters, a
:class:`RPNParams` or :class:`CARParams`) and named ``presets`` (small overrides per paper / benchmark).
Unknown keys raise :class:`~nighttrack.errors.ConfigError`; unknown names raise ``UnknownNameError``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from nighttrack.config import from_mapping, in_range
from nighttrack.errors import ConfigError, UnknownNameError

if TYPE_CHECKING:  # the networks (torch) are imported by load_variant: listing names stays light
    from .models import ModelConfig

PRESET_DIR = Path(__file__).resolve().parent / "presets"


@dataclass(frozen=True)
class RPNParams:
    """SiamRPN++ test-time hyperparameters (pysot ``cfg.TRACK`` / ``cfg.ANCHOR``).

    Attributes:
        exemplar_size: template crop side in px (127).
        instance_size: search crop side in px (255 or 287).
        base_size: added to the score size (8 for R50/MobileNetV2, 0 for AlexNet).
        context_amount: context margin as a fraction of (w + h) (0.5).
        penalty_k: scale/ratio change penalty strength (>= 0).
        window_influence: weight of the cosine (Hann) window in [0, 1].
        lr: box-size update rate in [0, 1].
        stride: total network stride in px (8).
        ratios: anchor aspect ratios h/w.
        scales: anchor scales (in stride units).
    """

    exemplar_size: int = 127
    instance_size: int = 255
    base_size: int = 8
    context_amount: float = 0.5
    penalty_k: float = field(default=0.04, metadata=in_range(0, None))
    window_influence: float = field(default=0.44, metadata=in_range(0, 1))
    lr: float = field(default=0.4, metadata=in_range(0, 1))
    stride: int = 8
    ratios: tuple[float, ...] = (0.33, 0.5, 1.0, 2.0, 3.0)
    scales: tuple[float, ...] = (8.0,)

    @property
    def score_size(self) -> int:
        """(instance - exemplar) // stride + 1 + base_size (trackers.md §3.2)."""
        return (self.instance_size - self.exemplar_size) // self.stride + 1 + self.base_size


@dataclass(frozen=True)
class CARParams:
    """SiamCAR test-time hyperparameters (``cfg.TRACK`` plus one ``HP_SEARCH`` row).

    Attributes:
        exemplar_size, instance_size, context_amount, stride: as for :class:`RPNParams`.
        score_size: the map side; the official tracker takes it as given (25 default), ours derives it
            as (instance - exemplar) // stride + 1 + 8 unless ``official`` is set.
        region_s, region_l: fractions of the exemplar size bounding the coarse ltrb (0.1, 0.44).
        hanming: use the Hann window.
        lr, penalty_k, window_lr: the per-dataset hp row (lr and window_lr in [0, 1], penalty_k >= 0).
    """

    exemplar_size: int = 127
    instance_size: int = 255
    score_size: int = 25
    context_amount: float = 0.5
    stride: int = 8
    region_s: float = 0.1
    region_l: float = 0.44
    hanming: bool = True
    lr: float = field(default=0.4, metadata=in_range(0, 1))
    penalty_k: float = field(default=0.2, metadata=in_range(0, None))
    window_lr: float = field(default=0.3, metadata=in_range(0, 1))


@dataclass(frozen=True)
class Variant:
    """One configuration: architecture, test-time parameters and where they came from."""

    tracker: str
    name: str
    model: ModelConfig
    params: Any
    preset: str
    help: str = ""


def _family(tracker: str):
    """The table entry of a tracker with presets; ``UnknownNameError`` for the others."""
    from .family import TRACKERS

    with_presets = [e.name for e in TRACKERS.entries() if e.presets]
    if tracker not in TRACKERS or not TRACKERS.entry(tracker).presets:
        raise UnknownNameError("tracker family", tracker, with_presets)
    return TRACKERS.entry(tracker)


def _read(tracker: str) -> dict[str, Any]:
    return _read_file(_family(tracker).preset_path())


@cache
def _read_file(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict) or "variants" not in data:
        raise ConfigError(f"{path}: expected a mapping with 'variants'")
    return data


def train_yaml() -> dict[str, Any]:
    """``presets/train.yaml``: the training configurations (``configs``) and the colour PCA."""
    return yaml.safe_load((PRESET_DIR / "train.yaml").read_text(encoding="utf-8"))


def trainable_trackers() -> list[str]:
    """The tracker families ``nighttrack train tracker`` trains: those with a training configuration of
    their own name in ``presets/train.yaml``."""
    from .family import TRACKERS

    configs = train_yaml()["configs"]
    return [name for name in TRACKERS.names() if name in configs]


def list_variants(tracker: str) -> list[str]:
    """Variant names of ``tracker`` (``siamrpnpp``: alex, mobilev2, r50, alex-narrow; ``siamcar``: r50)."""
    try:
        return sorted(_read(tracker)["variants"])
    except UnknownNameError:
        return []


def default_variant(tracker: str) -> str | None:
    """The variant ``tracker`` builds when none is named (``None`` for a tracker without variants)."""
    try:
        return str(_read(tracker)["default_variant"])
    except UnknownNameError:
        return None


def default_preset(tracker: str, variant: str | None = None) -> str | None:
    """The preset ``tracker``/``variant`` uses when none is named (``None``: the params' defaults only)."""
    data = _variant_data(tracker, variant or default_variant(tracker))
    preset = data.get("default_preset")
    return None if preset is None else str(preset)


def list_presets(tracker: str, variant: str) -> list[str]:
    """Preset names of one variant (e.g. ``pysot``, ``sct``, ``cgdenoiser``, ``uav123``)."""
    return sorted(_variant_data(tracker, variant).get("presets", {}))


def _variant_data(tracker: str, variant: str) -> dict[str, Any]:
    variants = _read(tracker)["variants"]
    if variant not in variants:
        raise UnknownNameError(f"{tracker} variant", variant, variants)
    return variants[variant]


def load_variant(
    tracker: str,
    variant: str | None = None,
    preset: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> Variant:
    """Resolve ``tracker``/``variant``/``preset`` plus keyword overrides into a :class:`Variant`.

    Raises:
        UnknownNameError: unknown tracker, variant or preset.
        ConfigError: an override or YAML key that the params dataclass does not have, or a bad type.
    """
    from .models import ModelConfig

    entry = _family(tracker)
    tracker = entry.name
    variant = variant or default_variant(tracker)
    data = _variant_data(tracker, variant)
    source = f"{tracker}.yaml:{variant}"
    model = from_mapping(ModelConfig, data["model"], f"{source}.model")
    presets = data.get("presets", {})
    preset = preset or data.get("default_preset")
    track = dict(data.get("track") or {})  # only what differs from the params dataclass's defaults
    if preset is not None:
        if preset not in presets:
            raise UnknownNameError(f"{tracker}/{variant} preset", preset, presets)
        track.update(presets[preset] or {})
    track.update(overrides or {})
    params = from_mapping(entry.options_class(), track, f"{source} (preset {preset}, options)")
    return Variant(tracker, variant, model, params, str(preset), data.get("help", ""))
