"""The builders the tracker family table names (imported lazily).

:func:`build_siamese` builds any Siamese tracker from its table row: the variant (architecture and
params) from the row's preset file, the network from its ``network`` class, the weights through the
kernel's :func:`nighttrack.weights.load_weights` (the row's registered weights, default and filter),
then the row's ``tracker`` class, which receives everything it keeps at construction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from nighttrack.config import from_mapping
from nighttrack.errors import InputContractError
from nighttrack.precision import check_precision
from nighttrack.registry import resolve
from nighttrack.weights import load_weights

from .family import TrackerEntry
from .identity import IdentityTracker
from .presets import Variant, load_variant


def _variant(entry: TrackerEntry, variant: str | None, preset: str | None, hyper: dict[str, Any]) -> Variant:
    if variant is not None and str(variant).endswith((".yaml", ".yml")):
        from .pysot_config import read_pysot_config

        spec = read_pysot_config(variant)
        if preset is not None or hyper:
            values = {**dataclasses.asdict(spec.params), **hyper}
            spec = dataclasses.replace(spec, params=from_mapping(type(spec.params), values, str(variant)))
        return spec
    return load_variant(entry.name, variant, preset, hyper)


def build_network(tracker: str, model: Any) -> Any:
    """The network of tracker family ``tracker`` for a variant's ``model`` config (its row's ``network``)."""
    from .family import TRACKERS

    return resolve(TRACKERS.entry(tracker).network)(model)


def build_siamese(
    entry: TrackerEntry,
    variant: str | None = None,
    weights: Any = None,
    preprocess: Any = None,
    device: str = "cpu",
    precision: str = "auto",
    preset: str | None = None,
    **hyper: Any,
) -> Any:
    """A Siamese tracker from its family table row; see :func:`nighttrack.trackers.build_tracker`."""
    official = bool(hyper.pop("official", False))
    fast = bool(hyper.pop("fast", False))
    spec = _variant(entry, variant, preset, hyper)
    net = resolve(entry.network)(spec.model)
    load_weights(net, weights, entry, variant=spec.name)
    net.eval()
    if fast:
        from .fast import optimize_for_inference

        net = optimize_for_inference(net)
    tracker_cls = resolve(entry.tracker)
    return tracker_cls(
        net,
        spec.params,
        preprocess,
        device,
        precision,
        official,
        variant=spec.name,
        preset=spec.preset,
        channels_last=fast,
    )


@dataclass(frozen=True)
class IdentityOptions:
    """The ``identity`` tracker has no options (its row's options class: any option is an error)."""


def build_identity(
    entry: TrackerEntry | None = None,
    variant=None,
    weights=None,
    preprocess=None,
    device="cpu",
    precision="auto",
    preset=None,
    **hyper: Any,
) -> IdentityTracker:
    """The identity tracker; it takes no weights, variant or options (:class:`IdentityOptions`)."""
    if weights is not None or variant is not None:
        raise InputContractError("tracker 'identity' takes no variant or weights")
    from_mapping(IdentityOptions, hyper, "tracker identity options", noun="option")
    check_precision(precision)  # checked for a clear error, though the identity tracker runs no network
    return IdentityTracker()
