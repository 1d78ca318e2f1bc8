"""Typed presets stored as data: ``presets/<family>.yaml`` holds named presets of one dataclass.

A preset file maps preset names to ``{field: value}``; unknown fields and wrongly typed values are a
:class:`~nighttrack.errors.ConfigError` naming the file, the preset and the key.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Any, TypeVar

import yaml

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


def _coerce(value: Any, default: Any, where: str) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def make_options(cls: type[T], values: dict[str, Any], source: str) -> T:
    """Build dataclass ``cls`` from ``values``, rejecting unknown keys and wrong types."""
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(f"{source}: unknown option(s) {', '.join(unknown)}; valid: {', '.join(fields)}")
    defaults = cls()
    coerced = {
        k: (v if v is None else _coerce(v, getattr(defaults, k), f"{source}: option '{k}'"))
        for k, v in values.items()
    }
    return dataclasses.replace(defaults, **coerced)  # type: ignore[type-var]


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
    values = dict(table[name])
    base = make_options(cls, values, f"{path} [{name}]")
    if overrides:
        fields = dataclasses.asdict(base)  # type: ignore[call-overload]
        fields.update(overrides)
        return make_options(cls, fields, label or f"{family} options")
    return base
