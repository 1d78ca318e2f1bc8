"""Registered builders behind :func:`nighttrack.trackers.build_tracker` (imported lazily)."""

from __future__ import annotations

import logging
from typing import Any

from nighttrack.errors import InputContractError
from nighttrack.precision import check_precision

from .identity import IdentityTracker
from .models import build_model
from .presets import load_variant
from .pretrained import DEFAULT_WEIGHTS, load_tracker_weights

log = logging.getLogger(__name__)


def _build(family: str, tracker_cls, variant, weights, preprocess, device, precision, preset, hyper):
    official = bool(hyper.pop("official", False))
    fast = bool(hyper.pop("fast", False))
    if variant is not None and str(variant).endswith((".yaml", ".yml")):
        from .pysot_config import read_pysot_config

        spec = read_pysot_config(variant)
        if preset is not None or hyper:
            import dataclasses

            from .presets import make_params

            values = {**dataclasses.asdict(spec.params), **hyper}
            spec = dataclasses.replace(spec, params=make_params(type(spec.params), values, str(variant)))
    else:
        spec = load_variant(family, variant, preset, hyper)
    net = build_model(spec.model)
    default = DEFAULT_WEIGHTS.get((family, spec.name))
    load_tracker_weights(net, weights, f"{family} {spec.name}", default)
    net.eval()
    if fast:
        from .fast import optimize_for_inference

        net = optimize_for_inference(net)
    tracker = tracker_cls(net, spec.params, preprocess, device, precision, official)
    tracker.variant = spec.name
    tracker.preset = spec.preset
    if fast:
        tracker.channels_last = True
    return tracker


def build_siamrpnpp(
    variant=None, weights=None, preprocess=None, device="cpu", precision="auto", preset=None, **hyper: Any
):
    """SiamRPN++; see :func:`nighttrack.trackers.build_tracker`."""
    from .siamrpn import SiamRPNTracker

    return _build("siamrpnpp", SiamRPNTracker, variant, weights, preprocess, device, precision, preset, hyper)


def build_siamcar(
    variant=None, weights=None, preprocess=None, device="cpu", precision="auto", preset=None, **hyper: Any
):
    """SiamCAR; see :func:`nighttrack.trackers.build_tracker`."""
    from .siamcar import SiamCARTracker

    return _build("siamcar", SiamCARTracker, variant, weights, preprocess, device, precision, preset, hyper)


def build_identity(
    variant=None, weights=None, preprocess=None, device="cpu", precision="auto", preset=None, **hyper: Any
) -> IdentityTracker:
    """The identity tracker; it takes no weights, variant or options."""
    if weights is not None or variant is not None or hyper:
        raise InputContractError("tracker 'identity' takes no variant, weights or options")
    check_precision(precision)  # checked for a clear error, though the identity tracker runs no network
    return IdentityTracker()
