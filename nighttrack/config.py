"""The one typed-config reader: a mapping (YAML block, CLI options, keyword overrides) -> a dataclass.

Every preset, options and params dataclass of nighttrack is read by :func:`from_mapping`. A dataclass
writes each default once, beside its documentation; a YAML preset holds only what differs from those
defaults. Unknown keys and values of the wrong type are a one-line :class:`ConfigError` naming the
source (file and block, or the options) and the key, e.g.::

    trackers/presets/siamrpnpp.yaml:alex (preset pysot, options): unknown key penalty (did you mean
        'penalty_k'?); valid: ...
    enhancer gamma options: gamma must be float; expected a number, got 'x'

Numbers are checked too: a float field takes only finite values (``gamma=.nan`` is an error naming the
option), and a field whose documentation gives a range carries it as metadata (:func:`in_range`, the
metadata key :data:`RANGE`), checked on every value read::

    lr: float = field(default=0.4, metadata=in_range(0, 1))    # lr in [0, 1]
    gamma: float = field(default=0.5, metadata=in_range(0, None, open_lo=True))    # gamma > 0
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

from .errors import ConfigError, quote

T = TypeVar("T")

_MISSING = object()


#: Field metadata key of a documented range: ``(lo, hi)``, inclusive, ``None`` for no bound.
RANGE = "range"
#: Field metadata key of which bounds of :data:`RANGE` are excluded: ``(lo open, hi open)``.
RANGE_OPEN = "range_open"


def in_range(
    lo: float | None, hi: float | None, *, open_lo: bool = False, open_hi: bool = False
) -> dict[str, Any]:
    """Field metadata for a documented range: ``field(default=..., metadata=in_range(0, 1))``.

    Bounds are inclusive unless ``open_lo`` / ``open_hi``; ``None`` is no bound. :func:`from_mapping`
    refuses a value outside it with a one-line error naming the key and the range.
    """
    return {RANGE: (lo, hi), RANGE_OPEN: (open_lo, open_hi)}


def range_text(f: dataclasses.Field) -> str:
    """The range of a field in words, e.g. ``[0, 1]``, ``> 0``; ``""`` when it has none."""
    if RANGE not in f.metadata:
        return ""
    lo, hi = f.metadata[RANGE]
    open_lo, open_hi = f.metadata.get(RANGE_OPEN, (False, False))
    if lo is not None and hi is not None:
        return f"{'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}"
    if lo is not None:
        return f"{'>' if open_lo else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if open_hi else '<='} {hi:g}"
    return ""


def _check_number(f: dataclasses.Field, value: Any, source: str, noun: str) -> None:
    """Finite floats (a NaN passes every comparison and scores nonsense) within the field's range."""
    numbers = value if isinstance(value, tuple) else (value,)
    for v in numbers:
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"{source}: {noun} {f.name} must be a finite number, got {v}")
    if RANGE not in f.metadata:
        return
    lo, hi = f.metadata[RANGE]
    open_lo, open_hi = f.metadata.get(RANGE_OPEN, (False, False))
    for v in numbers:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        below = lo is not None and (v <= lo if open_lo else v < lo)
        above = hi is not None and (v >= hi if open_hi else v > hi)
        if below or above:
            where = range_text(f)
            where = f"in {where}" if where[0] in "[(" else where
            raise ConfigError(f"{source}: {noun} {f.name} must be {where}, got {v:g}")


def _hints(cls: type) -> dict[str, Any]:
    """The field types of ``cls``, evaluated (``from __future__ import annotations`` stores strings)."""
    try:
        return typing.get_type_hints(cls)
    except Exception:  # noqa: BLE001 - an annotation that does not evaluate: fall back to the defaults' types
        return {}


def _describe(tp: Any) -> tuple[str, str]:
    """(type name, what a value must look like) for messages."""
    origin = typing.get_origin(tp)
    if tp is bool:
        return "bool", "true or false"
    if tp is int:
        return "int", "an integer"
    if tp is float:
        return "float", "a number"
    if tp is str:
        return "str", "a string"
    if origin is tuple:
        args = typing.get_args(tp)
        if args and args[-1] is not Ellipsis:
            return "list", f"a list of {len(args)}"
        return "list", "a list"
    if origin in (dict, Mapping) or tp is dict:
        return "mapping", "a mapping"
    return getattr(tp, "__name__", str(tp)), str(tp)


def _optional(tp: Any) -> tuple[bool, Any]:
    """(accepts None, the type without None)."""
    origin = typing.get_origin(tp)
    if origin is typing.Union or (hasattr(types, "UnionType") and isinstance(tp, types.UnionType)):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) < len(typing.get_args(tp)):
            return True, args[0] if len(args) == 1 else Any
    return False, tp


def _coerce(value: Any, tp: Any) -> Any:
    """``value`` as type ``tp``; raises ``TypeError`` when it is not one."""
    optional, tp = _optional(tp)
    if value is None:
        if optional:
            return None
        raise TypeError
    origin = typing.get_origin(tp)
    if tp is bool:
        if not isinstance(value, bool):
            raise TypeError
        return value
    if tp is int:
        # 287.0 is an integer (a YAML or JSON writer may add the point); 255.5 is not
        if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
            raise TypeError
        return int(value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise TypeError
        return value
    if origin is tuple:
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
            raise TypeError
        items = list(value)
        args = typing.get_args(tp)
        if args and args[-1] is Ellipsis:
            return tuple(_coerce(v, args[0]) for v in items)
        if args:
            if len(items) != len(args):
                raise TypeError
            return tuple(_coerce(v, a) for v, a in zip(items, args))
        return tuple(items)
    if origin in (dict, Mapping) or tp is dict:
        if not isinstance(value, Mapping):
            raise TypeError
        return dict(value)
    return value  # Any, Literal, classes: the dataclass checks them itself (__post_init__)


def _type_of(f: dataclasses.Field, hints: dict[str, Any]) -> Any:
    if f.name in hints:
        return hints[f.name]
    if f.default is not dataclasses.MISSING and f.default is not None:
        return type(f.default)
    return Any


def unknown_keys_message(source: str, unknown: Iterable[Any], valid: Iterable[str], noun: str = "key") -> str:
    """The one-line message for keys a dataclass does not have, with the closest valid key of each
    misspelt one: ``denoiser cgd options: unknown option latnt (did you mean 'latent'?); valid: ...``."""
    unknown, valid = [str(k) for k in unknown], sorted(valid)
    if not valid:
        return f"{source}: takes no {noun}s, got {', '.join(unknown)}"
    hints = []
    for key in unknown:
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        hints.append(f"{key} (did you mean '{close[0]}'?)" if close else key)
    plural = "s" if len(unknown) > 1 else ""
    return f"{source}: unknown {noun}{plural} {', '.join(hints)}; valid: {', '.join(valid)}"


def from_mapping(
    cls: type[T],
    data: Mapping[str, Any] | None,
    source: str,
    *,
    noun: str = "key",
    base: T | None = None,
    exclude: Iterable[str] = (),
) -> T:
    """Build dataclass ``cls`` from ``data``, checking every key and value.

    Args:
        cls: a dataclass; its field annotations give the types (bool, int, float, str, tuples, dicts,
            ``X | None``), its defaults fill what ``data`` leaves out.
        data: the values (a YAML block, options, overrides); ``None`` is empty.
        source: where the values come from, first in every message (file and block, or ``"enhancer
            dce options"``).
        noun: what the keys are called in messages (``"key"`` for files, ``"option"`` for options).
        base: an instance whose values fill what ``data`` leaves out instead of the defaults.
        exclude: fields that ``data`` may not set (set by the caller, e.g. a preset's ``name``).

    Returns:
        The instance (numbers converted: ``287.0`` -> ``287`` for an int, ``1`` -> ``1.0`` for a float,
        lists -> tuples).

    Raises:
        ConfigError: an unknown key, a value of the wrong type, a float that is NaN or infinite, a value
            outside the field's documented range (:func:`in_range`), or a field without default left out.
    """
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    valid = sorted(set(fields) - set(exclude))
    data = dict(data or {})
    unknown = sorted(k for k in data if k not in valid)
    if unknown:
        raise ConfigError(unknown_keys_message(source, unknown, valid, noun))
    hints = _hints(cls)
    values: dict[str, Any] = {}
    for key, value in data.items():
        tp = _type_of(fields[key], hints)
        try:
            values[key] = _coerce(value, tp)
        except (TypeError, ValueError):
            name, desc = _describe(_optional(tp)[1])
            got = quote(value)
            raise ConfigError(f"{source}: {key} must be {name}; expected {desc}, got {got}") from None
        _check_number(fields[key], values[key], source, noun)
    if base is not None:
        return dataclasses.replace(base, **values)  # type: ignore[type-var]
    missing = [
        n
        for n, f in fields.items()
        if n not in values and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise ConfigError(f"{source}: missing {noun}(s) {', '.join(missing)}")
    return cls(**values)


def to_mapping(obj: Any) -> dict[str, Any]:
    """The fields of a dataclass instance as a plain dict (tuples kept), for overrides on top of it."""
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}
