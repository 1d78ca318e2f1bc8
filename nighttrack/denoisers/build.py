"""Builders of the ``cgd`` family of stages: weights, configuration, variant and inference options."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import torch

from ..errors import CheckpointMismatchError, InputContractError, MissingWeightsError
from ..logs import ONCE
from ..weights import load_state_dict_file, load_strict, resolve_weights, unwrap_state_dict
from .cgd import CGD, parse_latent
from .config import CGDConfig, get_config
from .stage import QUIRKS, CGDStage
from .zoo import DEFAULT_WEIGHTS, WEIGHT_CONFIGS, WEIGHTS, identify

log = logging.getLogger(__name__)

#: ``weights`` values that mean "random initialisation" (training from scratch, tests).
RANDOM = ("random", "scratch")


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


def load_cgd_state(net: CGD, state: dict[str, torch.Tensor], source: str, allow_pe_drop: bool = True) -> None:
    """Strictly load ``state`` into ``net``; ``pe.*`` keys are dropped (logged) when ``net`` has no DPE.

    A mismatch names the keys and the configuration the checkpoint looks like.
    """
    has_pe = any(k.startswith("pe.") for k in state)
    drop = ("pe.",) if has_pe and not net.config.with_pe and allow_pe_drop else ()
    try:
        load_strict(net, state, source=source, drop=drop)
    except CheckpointMismatchError as exc:
        match = identify(state)
        hint = (
            f"it {'is' if match.exact else 'looks most like'} configuration {match.label}"
            if match
            else "it matches no stored configuration"
        )
        want = f"{net.config.name} (variant {net.config.variant})"
        raise CheckpointMismatchError(f"{exc}; expected configuration {want}; {hint}") from None


def build_cgd(
    weights: str | os.PathLike | None = None,
    config: str | CGDConfig | None = None,
    variant: str | None = None,
    mkcr: bool | None = None,
    nrtc: bool | None = None,
    latent: str = "mean",
    seed: int | None = None,
    resolution: str | None = None,
    precision: str = "auto",
    official: bool = False,
    quirks: tuple[str, ...] = (),
    train: bool = False,
    channels_last: bool = True,
    check_inputs: bool = True,
    compile: str = "none",
) -> CGDStage:
    """Build the ``cgd`` stage.

    Args:
        weights: a file (``.pth``/``.pt``/``.safetensors``, bare or ``{'params': ...}``), a registered
            name (``cgd/official``, ``cgd/small``, ``cgd/small-mkcr``, ``cgd/small-nrtc``), ``"random"``
            for an untrained network, or ``None`` for the bundled weights of the variant.
        config: configuration name (``official``, ``small``, ``tiny``) or a :class:`CGDConfig`; by
            default taken from the registered weights, or recognised from the file's keys and shapes.
        variant: ``full``, ``mkcr`` (MKCR only: nrtc=False) or ``nrtc`` (NRTC only: mkcr=False).
        mkcr, nrtc: the ablation switches (alternative to ``variant``).
        latent: ``mean`` (default, deterministic), ``sample`` or ``ensemble:K``.
        seed: seed of the private generator for ``sample`` / ``ensemble`` (None: torch's global RNG).
        resolution: ``official``, ``native``, ``half`` or ``quarter``; default: the configuration's own.
        precision: ``auto`` (default; see :mod:`nighttrack.precision`), ``fp32``, ``bf16`` or ``fp16`` (CUDA).
        official: reproduce every official quirk (random latents from the global RNG, height-only
            resize check) and the official resolution handling.
        quirks: a subset of the official quirks (:data:`~nighttrack.denoisers.stage.QUIRKS`).
        train: keep the training-only posterior estimator (DPE) in the network.
        channels_last, check_inputs, compile: see :class:`~nighttrack.denoisers.stage.CGDStage`.
    """
    parse_latent(latent)
    mkcr, nrtc = _variant_flags(variant, mkcr, nrtc)
    v = {(True, True): "full", (True, False): "mkcr", (False, True): "nrtc"}.get(
        (True if mkcr is None else mkcr, True if nrtc is None else nrtc)
    )
    if v is None:
        raise InputContractError("cgd: mkcr=False with nrtc=False is not a variant (use denoiser 'none')")
    random_init = isinstance(weights, str) and weights in RANDOM
    state: dict[str, torch.Tensor] | None = None
    source = "random init"
    registered = None
    if not random_init:
        name = DEFAULT_WEIGHTS[v] if weights is None else weights
        path = resolve_weights(name, WEIGHTS, "denoiser cgd")
        if isinstance(name, str) and name in WEIGHT_CONFIGS:
            registered = WEIGHT_CONFIGS[name]
        assert path is not None
        source = str(path)
        state = unwrap_state_dict(load_state_dict_file(path), source=source)
    if isinstance(config, CGDConfig):
        cfg = config
    elif config is not None:
        cfg = get_config(config)
    elif registered is not None:
        cfg = get_config(registered[0], mkcr=registered[1], nrtc=registered[2])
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
    cfg = cfg.replace(with_pe=train, **overrides)
    net = CGD(cfg, latent=latent, generator=None if seed is None else torch.Generator().manual_seed(seed))
    if state is not None:
        load_cgd_state(net, state, source)
        log.info("cgd: loaded %s (configuration %s, variant %s)", source, cfg.name, cfg.variant, extra=ONCE)
    net.train(train)
    if official:
        quirks = QUIRKS
    stage = CGDStage(
        net,
        resolution=resolution or ("official" if official else cfg.resolution),
        precision=precision,
        quirks=quirks,
        channels_last=channels_last,
        check_inputs=check_inputs,
        compile=compile,
    )
    stage.weights_source = source
    return stage


def bundled_weights_present() -> dict[str, bool]:
    """Which bundled CGD weights files are in the package (for tests and ``--help`` texts)."""
    out = {}
    for name, spec in WEIGHTS.items():
        if spec.bundled:
            out[name] = (Path(__file__).parent / spec.bundled).is_file()
    return out


__all__ = ["build_cgd", "load_cgd_state", "bundled_weights_present", "MissingWeightsError"]
