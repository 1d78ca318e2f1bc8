"""Siamese trackers: SiamRPN++ (alex, mobilev2, r50, alex-narrow), SiamCAR, SiamBAN, SiamGAT and SiamMask;
correlation-filter trackers from OpenCV contrib (``csrt``, ``kcf``, ``mosse``: frame level, no weights,
:mod:`nighttrack.trackers.cf`); plus ``identity``.

Public API::

    build_tracker(name, variant=None, weights=None, preprocess=None, device="cpu", precision="auto",
                  preset=None, **hyper) -> tracker   # .net, .init(frame, box), .track(frame)
    TRACKERS, list_trackers(), list_variants(name), list_presets(name, variant)
    tracker_loss(sequences, name, ...) -> TrackerLoss   # the frozen tracker's loss, for a stage's training

Frames are H x W x 3 uint8 BGR, boxes (x, y, w, h) px 0-based. ``hyper`` overrides any field of the
variant's params (``penalty_k=0.2``, ``instance_size=255``) and takes ``official=True`` (reproduce the
official quirks) and ``fast=True`` (inference-optimised network: BN folded, channels-last).
The crop chain (:func:`nighttrack.chain.build_chain`) lives in the kernel.
"""

from __future__ import annotations

from typing import Any

from .family import TRACKERS, WEIGHTS
from .presets import (
    default_preset,
    default_variant,
    list_presets,
    list_variants,
    load_variant,
    trainable_trackers,
)


def build_tracker(
    name: str,
    variant: str | None = None,
    weights: Any = None,
    preprocess: Any = None,
    device: str = "cpu",
    precision: str = "auto",
    preset: str | None = None,
    **hyper: Any,
) -> Any:
    """Build a tracker by registered name (``siamrpnpp``, ``siamcar``, ``siamgat``, ``csrt``, ``kcf``,
    ``mosse``, ``identity``; a correlation-filter tracker takes only ``preprocess``, ``device`` and its
    options as ``hyper``).

    Args:
        name: tracker family.
        variant: configuration (``list_variants(name)``); default: the family's default
            (``siamrpnpp``: ``alex-narrow`` with our bundled SynthDark weights; ``siamcar``: ``r50``;
            ``siamgat``: ``googlenet``).
        weights: checkpoint path or registered name (``WEIGHTS``, the family table's); ``None``: the default
            (bundled for ``alex-narrow``; random init, logged, for the official variants);
            ``"random"``: random initialisation in every case.
        preprocess: a :class:`nighttrack.chain.StageChain` for the template / search crops.
        device: ``"cpu"`` or a CUDA device.
        precision: ``"auto"`` (default: bf16 only where it is native, see :mod:`nighttrack.precision`),
            ``"fp32"`` (exact), ``"bf16"`` (autocast) or ``"fp16"`` (autocast, CUDA only).
        preset: a named override set (``list_presets(name, variant)``), e.g. ``sct``, ``cgdenoiser``.
        **hyper: params overrides, plus ``official`` and ``fast`` (bool).
    """
    return TRACKERS.build_with_entry(
        name,
        variant=variant,
        weights=weights,
        preprocess=preprocess,
        device=device,
        precision=precision,
        preset=preset,
        **hyper,
    )


def list_trackers() -> list[str]:
    """Registered tracker names."""
    return TRACKERS.names()


def official_order(name: str) -> str:
    """The stage order of the official CGDenoiser pipeline for tracker ``name`` (its table row's)."""
    return TRACKERS.entry(name).official_order


__all__ = [
    "TRACKERS",
    "WEIGHTS",
    "build_tracker",
    "default_preset",
    "default_variant",
    "list_presets",
    "list_trackers",
    "list_variants",
    "load_variant",
    "official_order",
    "trainable_trackers",
]


def tracker_loss(sequences: Any, name: str = "siamrpnpp", **options: Any) -> Any:
    """The frozen tracker ``name``'s pysot loss on pairs from ``sequences``, as an objective for a stage
    that runs before it (:class:`nighttrack.trackers.task.TrackerLoss`; ``options``: its arguments)."""
    from .task import TrackerLoss

    return TrackerLoss(sequences, name=name, **options)
