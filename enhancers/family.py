"""The enhancer family table: one row per enhancer (builder, options class, weights, default weights).

Each row names its builder, its options dataclass (every default written once, there), its registered
checkpoints (file, source URL, sha256, licence; nothing is downloaded here) and its default weights.
See ``docs/extending.md`` to add an enhancer.
"""

from __future__ import annotations

from nighttrack.registry import Registry
from nighttrack.weights import WeightsSpec

_ZERO_DCE = "https://github.com/Li-Chongyi/Zero-DCE_extension/raw/09f202b690f82da939b8e6ec8535960ae97ad8bd"
_SCT = "https://github.com/vision4robotics/SCT/raw/88956a58a6a07c94190e6cee4bba18f18760705d"
_DARKLIGHTER = "https://github.com/vision4robotics/DarkLighter/raw/e8658f446c54264981c02c06a6e10b668fd066bc"

_B = "nighttrack.enhancers.builders"
_DCE_WEIGHTS = (
    WeightsSpec(
        name="dce/night",
        file="dce_night.safetensors",
        sha256="d3a7ee113d60b9eedcdf0ba92fdca4f9feb8e0a30b2a83535724c4e9f4257ce4",
        license="Apache-2.0 (trained by nighttrack; see docs/enhancers.md)",
        bundled="weights/dce_night.safetensors",
        package="nighttrack.enhancers",
        notes="our zero-reference DCE++ for the chain (preset dce-night, calibrated SynthDark v9 night "
        "frames); see weights/dce_night.md",
    ),
    WeightsSpec(
        name="dce/nighttrack",
        file="dce_nighttrack.safetensors",
        sha256="3cbc73f0cb8c00525fc9dda32f5781eafd73ddbc22c746c2e5fca64419732fd0",
        license="Apache-2.0 (trained by nighttrack; see docs/enhancers.md)",
        bundled="weights/dce_nighttrack.safetensors",
        package="nighttrack.enhancers",
        notes="our zero-reference DCE++ (preset dce-cpu, SynthDark); see weights/dce_nighttrack.md",
    ),
    WeightsSpec(
        name="dce/official",
        file="zero_dce_pp_Epoch99.pth",
        url=f"{_ZERO_DCE}/Zero-DCE++/snapshots_Zero_DCE++/Epoch99.pth",
        sha256="ca8855b90df9a80fa4195a831f33d3476b1964f787eb70602797c773067f3b84",
        license="CC BY-NC 4.0 (non-commercial use only; keep the attribution)",
        notes="Li, Guo, Loy, TPAMI 2021; 52,395 bytes; same bytes as CGDenoiser checkpoint/DCE/model.pth",
    ),
)
_SCT_WEIGHTS = (
    WeightsSpec(
        name="sct/official",
        file="sct_model_latest.pth",
        url=f"{_SCT}/SCT/log/SCT/models/model_latest.pth",
        license="none stated (the SCT repository has no LICENSE file): do not redistribute",
        notes="plain state_dict of 108 keys (about 31.7 MB in fp32)",
    ),
)
_DARKLIGHTER_WEIGHTS = (
    WeightsSpec(
        name="darklighter/official",
        file="darklighter_Epoch193.pth",
        url=f"{_DARKLIGHTER}/snapshots/Epoch193.pth",
        license="none stated (the DarkLighter repository has no LICENSE file): do not redistribute",
        notes="the checkpoint the official test script uses; 304,045 bytes, sha256 starts da720ff9",
    ),
)

ENHANCERS = Registry("enhancer")
ENHANCERS.add(
    "none", "nighttrack.stage:build_identity", help="no enhancement", options="nighttrack.stage:StageOptions"
)
ENHANCERS.add(
    "dce",
    f"{_B}:build_learned",
    help="Zero-DCE++ (bundled weights)",
    aliases=("dce++", "zerodce++"),
    options="nighttrack.enhancers.dce:DCEOptions",
    package="nighttrack.enhancers",
    weights=_DCE_WEIGHTS,
    # our DCE++ for the chain; ``dce/nighttrack`` (the first bundled weights) is kept for comparison
    default_weights="dce/night",
    kwargs={"stage": "nighttrack.enhancers.dce:DCEEnhancer"},
)
ENHANCERS.add(
    "sct",
    f"{_B}:build_learned",
    help="SCT, spatial-channel Transformer U-Net",
    options="nighttrack.enhancers.sct:SCTOptions",
    package="nighttrack.enhancers",
    weights=_SCT_WEIGHTS,
    kwargs={"stage": "nighttrack.enhancers.sct:SCTEnhancer"},
)
ENHANCERS.add(
    "darklighter",
    f"{_B}:build_learned",
    help="DarkLighter (ME-Net)",
    options="nighttrack.enhancers.darklighter:DarkLighterOptions",
    package="nighttrack.enhancers",
    weights=_DARKLIGHTER_WEIGHTS,
    kwargs={"stage": "nighttrack.enhancers.darklighter:DarkLighterEnhancer"},
)
ENHANCERS.add(
    "gamma",
    f"{_B}:build_classical",
    help="gamma, fixed or adaptive to the crop",
    options="nighttrack.enhancers.classical:GammaOptions",
    kwargs={"stage": "nighttrack.enhancers.classical:GammaEnhancer"},
)
ENHANCERS.add(
    "clahe",
    f"{_B}:build_classical",
    help="CLAHE on the Lab lightness (OpenCV)",
    options="nighttrack.enhancers.classical:ClaheOptions",
    kwargs={"stage": "nighttrack.enhancers.classical:ClaheEnhancer"},
)

#: Every registered enhancer checkpoint, name -> spec.
WEIGHTS: dict[str, WeightsSpec] = ENHANCERS.weights()
#: Default registered weights per enhancer (None: random initialisation), read from the table.
DEFAULT_WEIGHTS: dict[str, str | None] = {e.name: e.default_for() for e in ENHANCERS.entries() if e.weights}
