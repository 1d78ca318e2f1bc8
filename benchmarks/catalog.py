"""Named benchmarks and known benchmark kinds (data in ``datasets.json``).

* :data:`BENCHMARKS` maps a name (``synthdark-mini``) to a lazy ``"module:function"`` that returns the
  benchmark's folder (a :class:`~pathlib.Path`) or a ready :class:`~nighttrack.benchmarks.Benchmark`;
  other parts add their names here (the function is imported only when the name is used).
* :func:`kind_of` maps a folder name to a known kind (UAVDark135, DarkTrack2021, NAT2021, NAT2021-L,
  UAVDark70), which fixes the attribute names and their order in attribute files.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from nighttrack.registry import Registry

#: Named benchmarks: name -> callable returning a folder Path (or a Benchmark).
BENCHMARKS = Registry("benchmark")
BENCHMARKS.add(
    "synthdark-mini",
    "nighttrack.synthdark:default_benchmark",
    help="SynthDark mini preset, generated into $NIGHTTRACK_HOME/benchmarks on first use",
)


@dataclass(frozen=True)
class BenchmarkKind:
    """A known benchmark family.

    Attributes:
        name: canonical name, e.g. ``"UAVDark135"``.
        prefixes: normalised folder-name prefixes (lower case, letters and digits) that select it.
        attributes: short attribute names in the order of the per-sequence flag files.
        attribute_names: short name -> full name.
        sequences: sequence count of the full release (``None`` when unknown).
    """

    name: str
    prefixes: tuple[str, ...]
    attributes: tuple[str, ...]
    attribute_names: dict[str, str]
    sequences: int | None


@lru_cache(maxsize=1)
def known_kinds() -> dict[str, BenchmarkKind]:
    """The kinds of ``datasets.json``, keyed by canonical name."""
    data = json.loads(resources.files(__package__).joinpath("datasets.json").read_text(encoding="utf-8"))
    return {
        name: BenchmarkKind(
            name=name,
            prefixes=tuple(entry["prefixes"]),
            attributes=tuple(entry["attributes"]),
            attribute_names=dict(entry["attribute_names"]),
            sequences=entry["sequences"],
        )
        for name, entry in data["kinds"].items()
    }


def attribute_long_names(kind: str | None = None) -> dict[str, str]:
    """Attribute code -> full name, from ``datasets.json`` (the one home of these names): the names of
    ``kind`` (e.g. ``"UAVDark135"``) first, then any other kind's for the codes it lacks (a benchmark of
    no known kind, such as SynthDark, writes UAVDark135's codes)."""
    kinds = known_kinds()
    order = ([kinds[kind]] if kind in kinds else []) + [k for name, k in kinds.items() if name != kind]
    out: dict[str, str] = {}
    for k in order:
        for code, full in k.attribute_names.items():
            out.setdefault(code, full)
    return out


def normalise(name: str) -> str:
    """Lower case, letters and digits only: ``"UAVDark135_TSP_out"`` -> ``"uavdark135tspout"``."""
    return re.sub(r"[^a-z0-9]", "", name.lower())


def kind_of(folder_name: str) -> BenchmarkKind | None:
    """The known kind whose longest prefix starts the normalised ``folder_name``, or ``None``."""
    key = normalise(folder_name)
    best: tuple[int, BenchmarkKind] | None = None
    for kind in known_kinds().values():
        for prefix in kind.prefixes:
            if key.startswith(prefix) and (best is None or len(prefix) > best[0]):
                best = (len(prefix), kind)
    return best[1] if best else None
