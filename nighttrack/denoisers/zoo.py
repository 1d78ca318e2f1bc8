"""Recognising which CGD configuration a checkpoint belongs to (from its keys and shapes).

The registered CGD weights themselves are rows' data in the family table (``family.py``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import torch

from .config import CGDConfig, get_config, preset_names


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
