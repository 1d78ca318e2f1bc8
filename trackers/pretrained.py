"""Registered tracker weights (as data) and the strict loader for official tracker checkpoints.

Accepted containers: a pysot ``model.pth`` (bare state_dict), a ``module.``-prefixed file, a training
snapshot ``{'epoch', 'state_dict', 'optimizer'}``, ``.safetensors``. Loading is on the CPU
(``weights_only=True``) and strict; the one deliberate relaxation is that missing BatchNorm
``num_batches_tracked`` counters (not used at inference) are filled with 0 and logged.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import torch
from torch import nn

from nighttrack.logs import ONCE
from nighttrack.weights import (
    WeightsSpec,
    load_state_dict_file,
    load_strict,
    resolve_weights,
    unwrap_state_dict,
)

log = logging.getLogger(__name__)

PYSOT_ZOO = "https://github.com/STVIR/pysot/blob/master/MODEL_ZOO.md"
SIAMCAR_ZOO = "https://github.com/ohhhyeahhh/SiamCAR#2-test"

#: name -> spec. Official files are never downloaded: the message says where to get and put them.
WEIGHTS: dict[str, WeightsSpec] = {
    "siamrpnpp/alex-pysot": WeightsSpec(
        "siamrpnpp/alex-pysot",
        "siamrpn_alex_dwxcorr.pth",
        PYSOT_ZOO,
        license="CC BY-SA 3.0",
        notes="experiments/siamrpn_alex_dwxcorr/model.pth",
    ),
    "siamrpnpp/mobilev2-pysot": WeightsSpec(
        "siamrpnpp/mobilev2-pysot",
        "siamrpn_mobilev2_l234_dwxcorr.pth",
        PYSOT_ZOO,
        license="CC BY-SA 3.0",
        notes="experiments/siamrpn_mobilev2_l234_dwxcorr/model.pth (CGDenoiser ships it too)",
    ),
    "siamrpnpp/r50-pysot": WeightsSpec(
        "siamrpnpp/r50-pysot",
        "siamrpn_r50_l234_dwxcorr.pth",
        PYSOT_ZOO,
        license="CC BY-SA 3.0",
        notes="experiments/siamrpn_r50_l234_dwxcorr/model.pth",
    ),
    "siamcar/r50-general": WeightsSpec(
        "siamcar/r50-general",
        "siamcar_general_model.pth",
        SIAMCAR_ZOO,
        container="state_dict",
        notes="SiamCAR general_model (VID, YTBB, DET, COCO, GOT-10k), used for OTB and UAV123",
    ),
    "siamrpnpp/alex-narrow-day": WeightsSpec(
        "siamrpnpp/alex-narrow-day",
        "siamrpnpp_alex_narrow_day.safetensors",
        bundled="weights/siamrpnpp_alex_narrow_day.safetensors",
        package="nighttrack.trackers",
        sha256="6734a2a7e10bc72f88b99ed222719c396353bfb9f3a5c489c4782b79e5af69e6",
        license="Apache-2.0",
        notes="ours: trained on SynthDark day frames only (the paper's setting: a daylight tracker at night)",
    ),
    "siamrpnpp/alex-narrow-synthdark": WeightsSpec(
        "siamrpnpp/alex-narrow-synthdark",
        "siamrpnpp_alex_narrow_synthdark.safetensors",
        bundled="weights/siamrpnpp_alex_narrow_synthdark.safetensors",
        package="nighttrack.trackers",
        license="Apache-2.0",
        notes="ours: trained on SynthDark v1 night and day frames on a 2-core CPU (docs/trackers.md)",
    ),
}

#: ``weights=RANDOM`` asks for the random initialisation even where a default file exists.
RANDOM = "random"

#: (tracker, variant) -> the weights used when ``weights=None`` (None: random init, logged).
DEFAULT_WEIGHTS: dict[tuple[str, str], str] = {
    ("siamrpnpp", "alex-narrow"): "siamrpnpp/alex-narrow-day",
}


def load_tracker_weights(
    net: nn.Module, weights: str | os.PathLike | None, kind: str, default: str | None = None
) -> Path | None:
    """Resolve ``weights`` (path, registered name, or None for ``default``) and load strictly.

    Returns the file loaded, or ``None`` (random init; also for ``weights="random"``). A bundled
    default that is absent from this build is logged and skipped; an explicit ``weights`` that is
    missing raises MissingWeightsError.
    """
    if isinstance(weights, str) and weights == RANDOM:
        log.info("%s: random initialisation (weights=%r)", kind, RANDOM)
        return None
    if weights is None and default is not None:
        spec = WEIGHTS[default]
        bundled = Path(__file__).resolve().parent / spec.bundled
        if not bundled.is_file():
            log.warning(
                "%s: bundled weights %s are not in this build; random init", kind, spec.bundled, extra=ONCE
            )
            return None
    path = resolve_weights(weights, WEIGHTS, kind, default)
    if path is None:
        log.warning("%s: no weights given; the network is randomly initialised", kind, extra=ONCE)
        return None
    state = unwrap_state_dict(load_state_dict_file(path), source=str(path))
    own = net.state_dict()
    filled = [k for k in own if k.endswith("num_batches_tracked") and k not in state]
    if filled:
        log.info("%s: %d BatchNorm num_batches_tracked counters not in the file; set to 0", path, len(filled))
        state = dict(state)
        for k in filled:
            state[k] = torch.zeros_like(own[k])
    load_strict(net, state, source=str(path), hint=f"expected a {kind} checkpoint")
    log.info("%s: loaded %s", kind, path, extra=ONCE)
    return path
