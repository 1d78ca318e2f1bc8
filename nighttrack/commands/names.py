"""The names the command line offers, read from where they are defined (never copied here).

* plug-in names: the family tables (``ENHANCERS``, ``DENOISERS``, ``TRACKERS``; listing names imports no
  torch) and the tracker preset files (variants);
* OPE rule sets: ``nighttrack/rules.json``, through the kernel's ``nighttrack.rules`` (light: building
  the parser imports no torch), so a rule added to the file is offered by every command.

Not a command itself (it is not in the CLI's table).
"""

from __future__ import annotations

from nighttrack.rules import DEFAULT_RULE, list_rules

__all__ = ["DEFAULT_RULE", "add_rule_argument", "plugin_names", "rule_names"]


def rule_names() -> tuple[str, ...]:
    """Every rule set of ``nighttrack/rules.json``, the default (``pysot``) first (the kernel's
    :func:`nighttrack.rules.list_rules`, which imports neither torch nor numpy)."""
    return tuple(list_rules())


def add_rule_argument(parser, what: str = "OPE rule set") -> None:
    """``--rule``: the rule sets of ``rules.json`` as choices, :data:`DEFAULT_RULE` by default
    (``parser``: a parser or an argument group; ``what``: the help before "(default pysot)")."""
    parser.add_argument(
        "--rule", default=DEFAULT_RULE, choices=rule_names(), help=f"{what} (default {DEFAULT_RULE})"
    )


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
