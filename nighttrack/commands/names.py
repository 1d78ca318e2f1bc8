"""The names the command line offers, read from where they are defined (never copied here).

* plug-in names: the family tables (``ENHANCERS``, ``DENOISERS``, ``TRACKERS``; listing names imports no
  torch) and the tracker preset files (variants);
* OPE rule sets: ``nighttrack/rules.json``, read as JSON without importing the OPE modules, so that
  building the parser stays light and a rule added to the file is offered by every command.

Not a command itself (it is not in the CLI's table).
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

#: The rule set every command defaults to (``nighttrack/rules.py`` holds the same name as DEFAULT_RULE).
DEFAULT_RULE = "pysot"


def rules_file() -> Path:
    """``rules.json`` of the installed kernel package (beside ``nighttrack/rules.py``)."""
    return Path(__file__).resolve().parents[1] / "rules.json"


@lru_cache(maxsize=4)
def _rule_names(path: Path) -> tuple[str, ...]:
    names = list(json.loads(path.read_text(encoding="utf-8"))["rules"])
    return tuple([DEFAULT_RULE] + [n for n in names if n != DEFAULT_RULE])


def rule_names() -> tuple[str, ...]:
    """Every rule set of ``rules.json``, the default (``pysot``) first."""
    return _rule_names(rules_file())


def plugin_names(kind: str) -> list[str]:
    """The registered names of a plug-in kind (``tracker``, ``enhancer``, ``denoiser``), sorted."""
    if kind == "tracker":
        from nighttrack.trackers.family import TRACKERS as table
    elif kind == "enhancer":
        from nighttrack.enhancers.family import ENHANCERS as table
    elif kind == "denoiser":
        from nighttrack.denoisers.family import DENOISERS as table
    else:
        raise ValueError(f"unknown plug-in kind {kind!r}")
    return table.names()


def names_help(kind: str) -> str:
    """``"none, dce, sct, ..."``: the names of a plug-in kind for a ``--help`` text (``none`` first)."""
    names = plugin_names(kind)
    return ", ".join(sorted(names, key=lambda n: (n != "none", n)))


def variants_help() -> str:
    """``"siamrpnpp: alex, alex-narrow, ...; siamcar: r50; ..."``: every tracker's variants (preset files)."""
    from nighttrack.trackers import list_variants

    parts = []
    for name in plugin_names("tracker"):
        variants = list_variants(name)
        if variants:
            parts.append(f"{name}: {', '.join(variants)}")
    return "; ".join(parts)
