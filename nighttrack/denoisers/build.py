"""Builders of the ``cgd`` family of stages: weights, configuration, variant and inference options.

The ``cgd``, ``cgd-mkcr`` and ``cgd-nrtc`` rows of the family table all name :func:`build_cgd_stage`
(the ablation rows fix ``variant``); their weights, defaults and filter are the table's.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from ..config import from_mapping
from ..errors import CheckpointMismatchError, InputContractError, MissingWeightsError
from ..logs import ONCE
from ..registry import Entry
from ..weights import is_random, load_state, read_state_dict, resolve_weights
from .cgd import CGD, parse_latent
from .config import CGDConfig, get_config
from .stage import QUIRKS, CGDStage
from .zoo import identify

log = logging.getLogger(__name__)


def _family() -> Entry:
    from .family import DENOISERS

    return DENOISERS.entry("cgd")


def _variant_flags(
    variant: str | None, mkcr: bool | None, nrtc: bool | None
) -> tuple[bool | None, bool | None]:
    if variant is None:
        return mkcr, nrtc
    flags = {"full": (True, True), "mkcr": (True, False), "nrtc": (False, True)}
    if variant not in flags:
        raise InputContractError(f"cgd variant: expected full, mkcr or nrtc, got {variant!r}")
    vm, vn = flags[variant]
    if (mkcr is not None and mkcr != vm) or (nrtc is not None and nrtc != vn):
        raise InputContractError(f"cgd variant {variant!r} contradicts mkcr={mkcr}, nrtc={nrtc}")
    return vm, vn


def drop_unused_pe(state: dict[str, torch.Tensor], net: CGD, source: str) -> dict[str, torch.Tensor]:
    """Checkpoint filter of the CGD rows: ``pe.*`` keys are dropped (logged) when ``net`` has no DPE
    (the posterior estimator is training-only; an inference network does not build it)."""
    if net.config.with_pe or not any(k.startswith("pe.") for k in state):
        return state
    dropped = [k for k in state if k.startswith("pe.")]
    log.info("%s: dropping %d 'pe.*' keys by choice", source, len(dropped))
    return {k: v for k, v in state.items() if not k.startswith("pe.")}


def load_cgd_state(net: CGD, state: dict[str, torch.Tensor], source: str) -> None:
    """Strictly load ``state`` into ``net`` through the family's filter (``pe.*`` dropped without DPE).

    A mismatch names the keys and the configuration the checkpoint looks like.
    """
    try:
        load_state(net, state, _family(), source)
    except CheckpointMismatchError as exc:
        match = identify(state)
        hint = (
            f"it {'is' if match.exact else 'looks most like'} configuration {match.label}"
            if match
            else "it matches no stored configuration"
        )
        want = f"{net.config.name} (variant {net.config.variant})"
        raise CheckpointMismatchError(f"{exc}; expected configuration {want}; {hint}") from None


@dataclass(frozen=True)
class CGDOptions:
    """The options of the ``cgd`` stage (``--denoiser-option K=V``; ``build_denoiser("cgd", **options)``).

    The network's architecture is its configuration (:class:`~nighttrack.denoisers.config.CGDConfig`,
    named by ``config``); these are how the stage is built and run. Every default is written here once.
    """

    #: Configuration name (``official``, ``small``, ``small-fast``, ``tiny``, ...) or a :class:`CGDConfig`;
    #: ``None``: the registered weights' own, else recognised from the file's keys and shapes.
    config: str | CGDConfig | None = None
    #: Ablation variant: ``full``, ``mkcr`` (MKCR only) or ``nrtc`` (NRTC only); ``None``: the row's.
    variant: str | None = None
    #: The ablation switches, an alternative to ``variant`` (``None``: the variant's).
    mkcr: bool | None = None
    nrtc: bool | None = None
    #: Latents: ``mean`` (the prior mean: deterministic), ``sample`` or ``ensemble:K`` (mean of K samples).
    latent: str = "mean"
    #: Seed of the private generator of ``sample`` / ``ensemble`` (``None``: torch's global RNG).
    seed: int | None = None
    #: ``official``, ``native``, ``half``, ``quarter`` or ``eighth``; ``None``: the registered weights'
    #: (``cgd/small-eighth``: ``eighth``), else the configuration's (``small-fast``: ``eighth``).
    resolution: str | None = None
    #: ``None``: the caller's precision (a run sets it to its own, resolved once); or ``auto``, ``fp32``,
    #: ``bf16``, ``fp16`` for a stage run on its own (see :class:`~nighttrack.denoisers.stage.CGDStage`).
    precision: str | None = None
    #: Reproduce every official quirk (latents drawn from the global RNG, the height-only resize check)
    #: and the official resolution handling.
    official: bool = False
    #: A subset of the official quirks (:data:`~nighttrack.denoisers.stage.QUIRKS`).
    quirks: tuple[str, ...] = ()
    #: Keep the training-only posterior estimator (DPE) in the network.
    train: bool = False
    #: Run the network channels-last; ``None``: the configuration's (``small-fast``: False, NCHW).
    channels_last: bool | None = None
    #: Check the shape and range of every input (see :class:`~nighttrack.stage.Stage`).
    check_inputs: bool = True
    #: ``torch.compile`` speed-ups: ``none``, ``kernels`` or ``network`` (see ``CGDStage``).
    compile: str = "none"


def build_cgd(weights: str | os.PathLike | None = None, **options: Any) -> CGDStage:
    """Build the ``cgd`` stage.

    Args:
        weights: a file (``.pth``/``.pt``/``.safetensors``, bare or ``{'params': ...}``), a registered
            name (``cgd/official``, ``cgd/small-fast`` and its ``-mkcr`` / ``-nrtc`` variants (the
            defaults), ``cgd/small``, ``cgd/small-mkcr``, ``cgd/small-nrtc``, ``cgd/small-eighth``),
            ``"random"`` for an untrained network, or ``None`` for the bundled weights of the variant.
        options: fields of :class:`CGDOptions` (an unknown or misspelt one is a one-line
            :class:`~nighttrack.errors.ConfigError` naming the closest valid option).
    """
    o = from_mapping(CGDOptions, options, "denoiser cgd options", noun="option")
    config, latent, quirks = o.config, o.latent, o.quirks
    parse_latent(latent)
    mkcr, nrtc = _variant_flags(o.variant, o.mkcr, o.nrtc)
    v = {(True, True): "full", (True, False): "mkcr", (False, True): "nrtc"}.get(
        (True if mkcr is None else mkcr, True if nrtc is None else nrtc)
    )
    if v is None:
        raise InputContractError("cgd: mkcr=False with nrtc=False is not a variant (use denoiser 'none')")
    family = _family()
    state: dict[str, torch.Tensor] | None = None
    source = "random init"
    registered = None
    if not is_random(weights):
        # CGD reads the file before building the network: the configuration may come from it
        name = family.default_for(v) if weights is None else weights
        table = family.weights_table()
        path = resolve_weights(name, table, family.label)
        if isinstance(name, str) and name in table:
            registered = table[name].architecture
        if path is None:  # pragma: no cover - every variant has a default
            raise MissingWeightsError(f"{family.label}: no weights for variant {v}")
        source = str(path)
        state = read_state_dict(path)
    if isinstance(config, CGDConfig):
        cfg = config
    elif config is not None:
        cfg = get_config(config)
    elif registered:
        cfg = get_config(registered["config"], mkcr=registered["mkcr"], nrtc=registered["nrtc"])
        if "resolution" in registered:  # weights trained through another resolution than the config's
            cfg = cfg.replace(resolution=registered["resolution"])
    elif state is not None:
        match = identify(state)
        if match is None or not match.exact:
            hint = f"; closest: {match.label}" if match else ""
            raise CheckpointMismatchError(
                f"{source}: not a CGDenoiser checkpoint of a stored configuration{hint}; pass config="
            )
        cfg = match.config
    else:
        cfg = get_config("official")
    overrides = {}
    if mkcr is not None:
        overrides["mkcr"] = mkcr
    if nrtc is not None:
        overrides["nrtc"] = nrtc
    cfg = cfg.replace(with_pe=o.train, **overrides)
    seed = o.seed
    net = CGD(cfg, latent=latent, generator=None if seed is None else torch.Generator().manual_seed(seed))
    if state is not None:
        load_cgd_state(net, state, source)
        log.info("cgd: loaded %s (configuration %s, variant %s)", source, cfg.name, cfg.variant, extra=ONCE)
    net.train(o.train)
    if o.official:
        quirks = QUIRKS
    stage = CGDStage(
        net,
        resolution=o.resolution or ("official" if o.official else cfg.resolution),
        precision=o.precision,
        quirks=quirks,
        channels_last=cfg.channels_last if o.channels_last is None else o.channels_last,
        check_inputs=o.check_inputs,
        compile=o.compile,
    )
    stage.weights_source = source
    return stage


def build_cgd_stage(entry: Entry, weights: str | os.PathLike | None = None, **options: Any) -> CGDStage:
    """The builder of the ``cgd``, ``cgd-mkcr`` and ``cgd-nrtc`` rows (``variant`` fixed by the row)."""
    stage = build_cgd(weights, **options)
    stage.name = entry.name  # the registered name the chain and the manifests report
    return stage


def bundled_weights_present() -> dict[str, bool]:
    """Which bundled CGD weights files are in the package (for tests and ``--help`` texts)."""
    out = {}
    for name, spec in _family().weights_table().items():
        if spec.bundled:
            out[name] = (Path(__file__).parent / spec.bundled).is_file()
    return out


__all__ = [
    "CGDOptions",
    "build_cgd",
    "build_cgd_stage",
    "load_cgd_state",
    "bundled_weights_present",
    "drop_unused_pe",
]
