"""Registered denoiser weights and recognising which configuration a checkpoint belongs to.

``cgd/official`` is the released checkpoint (not bundled: get it from the official repository).
``cgd/small``, ``cgd/small-mkcr`` and ``cgd/small-nrtc`` are our weights (the small configuration at
``resolution=quarter``), trained for the tracker on the chain's own pairs (our DCE++ on SynthDark v9
search regions, with a feature term on the daylight tracker's backbone) and
bundled under ``nighttrack/denoisers/weights/`` (fp16 safetensors, inference keys only); see
``weights/README.md`` for the commands that trained them and what they measure.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import torch

from ..weights import WeightsSpec
from .config import CGDConfig, get_config, preset_names

_PKG = "nighttrack.denoisers"

WEIGHTS: dict[str, WeightsSpec] = {
    "cgd/official": WeightsSpec(
        name="cgd/official",
        file="cgdenoiser_model.pth",
        url="https://github.com/vision4robotics/CGDenoiser/blob/main/checkpoint/CGD/model.pth",
        license="see the official repository (vision4robotics/CGDenoiser)",
        container="params",
        notes="the released CGD(dim=16, kernel_size=3, kernel_num=20); 222 keys incl. 54 pe.*",
    ),
    "cgd/small": WeightsSpec(
        name="cgd/small",
        file="cgd_small.safetensors",
        bundled="weights/cgd_small.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, full model, trained on SynthDark pairs on the CPU",
    ),
    "cgd/small-mkcr": WeightsSpec(
        name="cgd/small-mkcr",
        file="cgd_small_mkcr.safetensors",
        bundled="weights/cgd_small_mkcr.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, MKCR only (nrtc=False)",
    ),
    "cgd/small-nrtc": WeightsSpec(
        name="cgd/small-nrtc",
        file="cgd_small_nrtc.safetensors",
        bundled="weights/cgd_small_nrtc.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, NRTC only (mkcr=False)",
    ),
}

#: registered weights -> (configuration, mkcr, nrtc).
WEIGHT_CONFIGS: dict[str, tuple[str, bool, bool]] = {
    "cgd/official": ("official", True, True),
    "cgd/small": ("small", True, True),
    "cgd/small-mkcr": ("small", True, False),
    "cgd/small-nrtc": ("small", False, True),
}

#: variant -> the bundled weights used when no weights are given.
DEFAULT_WEIGHTS = {"full": "cgd/small", "mkcr": "cgd/small-mkcr", "nrtc": "cgd/small-nrtc"}


@dataclass(frozen=True)
class Match:
    """How well a state_dict fits one configuration: exact, or the number of agreeing keys."""

    config: CGDConfig
    exact: bool
    agreeing: int

    @property
    def label(self) -> str:
        return (
            f"{self.config.name} (variant {self.config.variant}, pe={'yes' if self.config.with_pe else 'no'})"
        )


@lru_cache(maxsize=64)
def _shapes(cfg: CGDConfig) -> dict[str, tuple[int, ...]]:
    from .cgd import CGD

    with torch.device("meta"):
        net = CGD(cfg)
    return {k: tuple(v.shape) for k, v in net.state_dict().items()}


def candidates() -> list[CGDConfig]:
    """Every stored configuration x variant x with/without DPE."""
    out = []
    for name in preset_names():
        for mkcr in (True, False):
            for nrtc in (True, False) if mkcr else (True,):
                for pe in (True, False):
                    out.append(get_config(name, mkcr=mkcr, nrtc=nrtc, with_pe=pe))
    return out


def identify(state: Mapping[str, torch.Tensor]) -> Match | None:
    """The stored configuration a CGD state_dict matches exactly, else the closest one (or None)."""
    shapes = {k: tuple(v.shape) for k, v in state.items()}
    best: Match | None = None
    for cfg in candidates():
        own = _shapes(cfg)
        if own == shapes:
            return Match(cfg, True, len(own))
        agreeing = sum(1 for k, s in own.items() if shapes.get(k) == s) - len(set(shapes) - set(own))
        if best is None or agreeing > best.agreeing:
            best = Match(cfg, False, agreeing)
    return best if best is not None and best.agreeing > 0 else None
