"""What a SynthDark split is for: training, validation, tuning or held out (``splits.json``).

A claim is measured on a held-out split; what is fitted or chosen on data (training, a recipe, a
quantization's calibration) uses the other roles. :func:`split_of` reads a generated folder's seed from
its ``synthdark.json``.
"""

from __future__ import annotations

import json
import os
from functools import cache
from pathlib import Path

from nighttrack.errors import InputContractError

from .cache import MANIFEST, read_manifest

#: The roles, in order.
ROLES = ("training", "validation", "tuning", "held-out")


@cache
def split_roles() -> dict[int, str]:
    """seed -> role, from ``splits.json``."""
    data = json.loads((Path(__file__).with_name("splits.json")).read_text(encoding="utf-8"))
    return {int(seed): role for role in ROLES for seed in data[role]}


def split_of(folder: str | os.PathLike) -> tuple[int, str | None]:
    """The seed of a generated SynthDark folder and its role (``None``: a seed the table does not list).

    Raises:
        InputContractError: ``folder`` is not a SynthDark folder (no readable generator manifest, or one
            without an integer seed).
    """
    path = Path(folder) / MANIFEST
    manifest = read_manifest(folder)
    if manifest is None:
        why = f"no {MANIFEST}" if not path.exists() else f"{MANIFEST} is not a readable JSON object"
        raise InputContractError(
            f"{folder}: not a generated SynthDark folder ({why}); "
            "make one with nighttrack data synth-benchmark --seed S"
        )
    if "synthdark" not in str(manifest.get("generator", "")) or "seed" not in manifest:
        raise InputContractError(f"{folder}: not a generated SynthDark folder (its manifest has no seed)")
    seed = manifest["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise InputContractError(f"{path}: key 'seed': expected an integer, got {seed!r:.40}")
    return seed, split_roles().get(seed)


def require_split(folder: str | os.PathLike, roles: tuple[str, ...], what: str) -> tuple[int, str]:
    """``(seed, role)`` of ``folder`` when its role is one of ``roles``; else a one-line error (a held-out
    split, or a seed the table does not list, is refused)."""
    seed, role = split_of(folder)
    if role not in roles:
        said = f"the {role} split" if role else "a seed splits.json does not list"
        allowed = sorted(s for s, r in split_roles().items() if r in roles)
        raise InputContractError(
            f"{folder}: seed {seed} is {said}; {what} uses only {'/'.join(roles)} splits "
            f"(seeds {', '.join(map(str, allowed))})"
        )
    return seed, role
