"""The builders the enhancer family table names: options from the row's options dataclass, then weights.

Each is called as ``builder(entry, weights, stage=..., **options)`` (the row and its ``kwargs``; see
:class:`nighttrack.registry.Entry`).
"""

from __future__ import annotations

import os
from typing import Any

from nighttrack.config import from_mapping
from nighttrack.errors import InputContractError
from nighttrack.registry import Entry, resolve
from nighttrack.stage import Stage
from nighttrack.weights import load_weights


def _split(options: dict[str, Any]) -> tuple[dict[str, Any], bool]:
    options = dict(options)
    check = bool(options.pop("check_inputs", True))
    return options, check


def _stage(entry: Entry, stage: str, options: dict[str, Any]) -> Stage:
    options, check = _split(options)
    typed = from_mapping(entry.options_class(), options, f"enhancer {entry.name} options", noun="option")
    return resolve(stage)(typed, check_inputs=check)


def build_learned(
    entry: Entry, weights: str | os.PathLike | None = None, *, stage: str, **options: Any
) -> Stage:
    """A learned enhancer: the row's stage class with its options, then its weights (strict load)."""
    built = _stage(entry, stage, options)
    built.weights_path = load_weights(built.net, weights, entry)
    # eval mode; SCT's official mode keeps the net in train mode inside train() itself
    return built.train(False)


def build_classical(entry: Entry, weights: Any = None, *, stage: str, **options: Any) -> Stage:
    """A classical enhancer (no network): the row's stage class with its options."""
    if weights is not None:
        raise InputContractError(f"enhancer '{entry.name}' takes no weights")
    return _stage(entry, stage, options)
