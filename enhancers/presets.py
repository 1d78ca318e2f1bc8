"""Named presets stored as data: ``presets/<family>.yaml`` holds named presets of one dataclass.

A preset file maps preset names to ``{field: value}``, read by the kernel's one typed-config reader
(:func:`nighttrack.config.from_mapping`): unknown fields and wrongly typed values are a
:class:`~nighttrack.errors.ConfigError` naming the file, the preset and the key. The stages themselves
have no preset file: their options dataclasses hold the defaults.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, TypeVar

import yaml

from nighttrack.config import from_mapping
from nighttrack.errors import ConfigError, UnknownNameError

PRESET_DIR = Path(__file__).resolve().parent / "presets"

T = TypeVar("T")


@functools.cache
def _read(path: Path) -> dict[str, dict[str, Any]]:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from exc
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ConfigError(f"{path}: expected a mapping of preset name -> {{field: value}}")
    return data


def preset_names(family: str, path: Path | None = None) -> list[str]:
    """Names of the presets in ``presets/<family>.yaml``."""
    return sorted(_read(path or PRESET_DIR / f"{family}.yaml"))


def load_preset(
    family: str, name: str, cls: type[T], overrides: dict[str, Any] | None = None, label: str | None = None
) -> T:
    """Preset ``name`` of ``presets/<family>.yaml`` as ``cls``, with ``overrides`` applied on top.

    ``label`` names the options in error messages (default ``"<family> options"``).
    """
    path = PRESET_DIR / f"{family}.yaml"
    table = _read(path)
    if name not in table:
        raise UnknownNameError(f"{family} preset", name, table)
    base = from_mapping(cls, table[name], f"{path} [{name}]", noun="option")
    if overrides:
        return from_mapping(cls, overrides, label or f"{family} options", noun="option", base=base)
    return base
