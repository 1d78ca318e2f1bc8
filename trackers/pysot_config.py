"""Read an official pysot ``experiments/<config>/config.yaml`` into our typed configuration.

Maps BACKBONE / ADJUST / RPN / ANCHOR / TRACK to a :class:`~nighttrack.trackers.models.ModelConfig`
and :class:`~nighttrack.trackers.presets.RPNParams`; the training-only sections (TRAIN, DATASET) and
CUDA are accepted and ignored. Unknown keys, SiamMask configs (MASK.MASK true) and other tracker types
raise :class:`~nighttrack.errors.ConfigError` naming the key. Use it as ``build_tracker("siamrpnpp",
variant="path/to/config.yaml")``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from nighttrack.config import from_mapping
from nighttrack.errors import ConfigError, MissingDataError

from .models import ModelConfig
from .presets import RPNParams, Variant

TOP = {
    "META_ARC",
    "CUDA",
    "BACKBONE",
    "ADJUST",
    "RPN",
    "MASK",
    "REFINE",
    "ANCHOR",
    "TRACK",
    "TRAIN",
    "DATASET",
}
IGNORED = {"TRAIN", "DATASET", "CUDA", "META_ARC", "REFINE"}
TRACK_KEYS = {
    "PENALTY_K": "penalty_k",
    "WINDOW_INFLUENCE": "window_influence",
    "LR": "lr",
    "EXEMPLAR_SIZE": "exemplar_size",
    "INSTANCE_SIZE": "instance_size",
    "BASE_SIZE": "base_size",
    "CONTEXT_AMOUNT": "context_amount",
}
#: TRACK keys pysot defines that the short-term SiamRPN tracker does not use.
TRACK_UNUSED = {
    "TYPE",
    "LOST_INSTANCE_SIZE",
    "CONFIDENCE_LOW",
    "CONFIDENCE_HIGH",
    "MASK_THERSHOLD",
    "MASK_OUTPUT_SIZE",
}


def _section(cfg: dict, key: str, source: str) -> dict:
    value = cfg.get(key) or {}
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {key} must be a mapping")
    return value


def _check(d: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(unknown)}; valid: {', '.join(sorted(allowed))}"
        )


def read_pysot_config(path: str | Path) -> Variant:
    """The :class:`~nighttrack.trackers.presets.Variant` described by a pysot config.yaml."""
    from nighttrack.io import read_input_text

    path = Path(path)
    if not path.exists():
        raise MissingDataError(f"{path}: pysot config not found")
    text = read_input_text(path, "pysot config")  # a regular file of a sane size, UTF-8
    try:
        cfg: dict[str, Any] = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    src = str(path)
    _check(cfg, TOP, src)
    if _section(cfg, "MASK", src).get("MASK"):
        raise ConfigError(f"{src}: MASK.MASK is true (SiamMask); only SiamRPN++ configs are supported")
    bb = _section(cfg, "BACKBONE", src)
    _check(
        bb, {"TYPE", "KWARGS", "PRETRAINED", "TRAIN_LAYERS", "LAYERS_LR", "TRAIN_EPOCH"}, f"{src}: BACKBONE"
    )
    adjust = _section(cfg, "ADJUST", src)
    _check(adjust, {"ADJUST", "TYPE", "KWARGS"}, f"{src}: ADJUST")
    rpn = _section(cfg, "RPN", src)
    _check(rpn, {"TYPE", "KWARGS"}, f"{src}: RPN")
    rk = dict(rpn.get("KWARGS") or {})
    _check(rk, {"anchor_num", "in_channels", "out_channels", "weighted"}, f"{src}: RPN.KWARGS")
    model: dict[str, Any] = {
        "backbone": str(bb.get("TYPE", "")).lower(),
        "backbone_kwargs": bb.get("KWARGS") or {},
    }
    if adjust.get("ADJUST"):
        ak = adjust.get("KWARGS") or {}
        _check(ak, {"in_channels", "out_channels"}, f"{src}: ADJUST.KWARGS")
        model["neck_in"], model["neck_out"] = ak["in_channels"], ak["out_channels"]
    rtype = str(rpn.get("TYPE", "DepthwiseRPN"))
    if rtype == "MultiRPN":
        model.update(head="multirpn", weighted=bool(rk.get("weighted", False)))
    elif rtype == "DepthwiseRPN":
        model.update(head="rpn", head_channels=int(rk.get("in_channels", 256)))
    else:
        raise ConfigError(f"{src}: RPN.TYPE {rtype!r} is not supported (DepthwiseRPN, MultiRPN)")
    model["anchor_num"] = int(rk.get("anchor_num", 5))
    track_cfg = _section(cfg, "TRACK", src)
    _check(track_cfg, set(TRACK_KEYS) | TRACK_UNUSED, f"{src}: TRACK")
    if track_cfg.get("TYPE", "SiamRPNTracker") != "SiamRPNTracker":
        raise ConfigError(f"{src}: TRACK.TYPE {track_cfg['TYPE']!r} is not SiamRPNTracker")
    track = {TRACK_KEYS[k]: v for k, v in track_cfg.items() if k in TRACK_KEYS}
    anchor = _section(cfg, "ANCHOR", src)
    _check(anchor, {"STRIDE", "RATIOS", "SCALES", "ANCHOR_NUM"}, f"{src}: ANCHOR")
    for key, name in (("STRIDE", "stride"), ("RATIOS", "ratios"), ("SCALES", "scales")):
        if key in anchor:
            track[name] = anchor[key]
    # what a file leaves out takes RPNParams' defaults, which are pysot's config.py defaults
    params = from_mapping(RPNParams, track, f"{src}: TRACK/ANCHOR")
    return Variant("siamrpnpp", path.stem, from_mapping(ModelConfig, model, f"{src}: model"), params, "file")
