"""Builders behind the ``ENHANCERS`` registry: options from presets/stages.yaml, then weights."""

from __future__ import annotations

import logging
import os
from typing import Any

from nighttrack.errors import InputContractError
from nighttrack.logs import ONCE
from nighttrack.stage import Identity, Stage
from nighttrack.weights import load_weights

from .presets import load_preset
from .weights import DEFAULT_WEIGHTS, WEIGHTS

log = logging.getLogger(__name__)

#: ``weights=RANDOM`` asks for a randomly initialised network even where bundled weights exist.
RANDOM = "random"


def _split(options: dict[str, Any]) -> tuple[dict[str, Any], bool]:
    options = dict(options)
    check = bool(options.pop("check_inputs", True))
    return options, check


def _learned(
    name: str, stage_cls: type, options_cls: type, weights: str | os.PathLike | None, options: dict
) -> Stage:
    options, check = _split(options)
    stage = stage_cls(
        load_preset("stages", name, options_cls, options, f"enhancer {name} options"), check_inputs=check
    )
    path = None
    if not (isinstance(weights, str) and weights == RANDOM):
        path = load_weights(
            stage.net, weights, WEIGHTS, f"enhancer {name}", default=DEFAULT_WEIGHTS.get(name)
        )
    if path is None:
        log.warning("enhancer %s: no weights given, the network is randomly initialised", name, extra=ONCE)
    stage.weights_path = path
    return stage.eval()


def build_none(weights: str | os.PathLike | None = None, **options: Any) -> Stage:
    if weights is not None:
        raise InputContractError("enhancer 'none' takes no weights")
    options, check = _split(options)
    if options:
        raise InputContractError(f"enhancer 'none' takes no options, got {', '.join(sorted(options))}")
    return Identity(check_inputs=check)


def build_dce(weights: str | os.PathLike | None = None, **options: Any) -> Stage:
    from .dce import DCEEnhancer, DCEOptions

    return _learned("dce", DCEEnhancer, DCEOptions, weights, options)


def build_sct(weights: str | os.PathLike | None = None, **options: Any) -> Stage:
    from .sct import SCTEnhancer, SCTOptions

    stage = _learned("sct", SCTEnhancer, SCTOptions, weights, options)
    return stage.train(False)  # official mode keeps the net in train mode inside train()


def build_darklighter(weights: str | os.PathLike | None = None, **options: Any) -> Stage:
    from .darklighter import DarkLighterEnhancer, DarkLighterOptions

    return _learned("darklighter", DarkLighterEnhancer, DarkLighterOptions, weights, options)


def _classical(name: str, stage_cls: type, options_cls: type, weights: Any, options: dict) -> Stage:
    if weights is not None:
        raise InputContractError(f"enhancer '{name}' takes no weights")
    options, check = _split(options)
    return stage_cls(
        load_preset("stages", name, options_cls, options, f"enhancer {name} options"), check_inputs=check
    )


def build_gamma(weights: Any = None, **options: Any) -> Stage:
    from .classical import GammaEnhancer, GammaOptions

    return _classical("gamma", GammaEnhancer, GammaOptions, weights, options)


def build_clahe(weights: Any = None, **options: Any) -> Stage:
    from .classical import ClaheEnhancer, ClaheOptions

    return _classical("clahe", ClaheEnhancer, ClaheOptions, weights, options)
