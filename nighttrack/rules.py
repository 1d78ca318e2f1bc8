"""OPE rule sets as data (``rules.json``): where the public toolkits differ (spec §3.3).

``pysot`` (default) is the STVIR/pysot rule behind the SCT, UDAT and CGDenoiser numbers; the others
reproduce pysot-toolkit, got10k's ExperimentOTB and ExperimentUAV123, the OTB/UAV123 MATLAB toolkit, and
pytracking's analysis (``pytracking`` for SCT's DiMP-family numbers, ``pytracking-uav`` for its 'uav' tag).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from functools import lru_cache
from importlib import resources

from nighttrack.errors import ConfigError, UnknownNameError

#: Default rule set.
DEFAULT_RULE = "pysot"

_CHOICES = {
    "success_mask": ("none", "wh_positive", "all_positive", "centre_positive"),
    "precision_mask": ("none", "wh_positive", "all_positive", "centre_positive"),
    "invalid_precision": ("hit", "miss"),
    "nan_gt": ("ok", "error"),
    "bad_prediction": ("miss", "error"),
    "frame0": ("tracker", "groundtruth"),
    "repair": ("none", "carry_previous", "carry_zero_size"),
    "norm_precision": ("pysot", "got10k", "pytracking"),
}


@dataclass(frozen=True)
class Rule:
    """One toolkit's scoring conventions (each field documented in ``rules.json``'s ``_comment``).

    Attributes:
        name: rule-set name (``--rule``).
        description: which toolkit it reproduces.
        success_mask: GT rows valid for the success curve; invalid rows are misses.
        precision_mask: GT rows valid for the precision curves.
        invalid_precision: ``"hit"`` (pysot, MATLAB, pytracking 'uav') or ``"miss"`` for invalid rows.
        drop_nan_gt: drop GT rows with any NaN (then the denominator counts valid rows only).
        nan_gt: ``"error"`` makes a NaN GT row an error (pytracking outside 'uav').
        bad_prediction: ``"error"`` makes a NaN prediction or a negative size an error (pytracking).
        frame0: ``"tracker"`` keeps the tracker's frame-0 line; ``"groundtruth"`` replaces it by the GT.
        repair: ``"carry_previous"`` (OTB MATLAB) / ``"carry_zero_size"`` (pytracking) give a bad
            prediction the previous frame's box.
        clip_iou: clip IoU to [0, 1].
        union_eps: added to the union (got10k: machine epsilon).
        norm_precision: normalised-centre-error definition, ``"pysot"``, ``"got10k"`` or ``"pytracking"``.
        pad_value: the value of the rows ``--pad`` appends (NaN, or 0 for pytracking's zero-padding).
    """

    name: str
    description: str
    success_mask: str
    precision_mask: str
    invalid_precision: str
    drop_nan_gt: bool
    nan_gt: str
    bad_prediction: str
    frame0: str
    repair: str
    clip_iou: bool
    union_eps: float
    norm_precision: str
    pad_value: float


@lru_cache(maxsize=1)
def rule_sets() -> dict[str, Rule]:
    """All rule sets of ``rules.json``, keyed by name."""
    return parse_rules(resources.files(__package__).joinpath("rules.json").read_text(encoding="utf-8"))


def parse_rules(text: str) -> dict[str, Rule]:
    """The rule sets of a ``rules.json`` text, keyed by name (each checked: its keys, its choices).

    Raises:
        ConfigError: a rule with missing or extra keys, or a value outside its field's choices.
    """
    data = json.loads(text)["rules"]
    expected = {f.name for f in fields(Rule)} - {"name"}
    out: dict[str, Rule] = {}
    for name, entry in data.items():
        if set(entry) != expected:
            raise ConfigError(
                f"rules.json: rule '{name}' has keys {sorted(entry)}, expected {sorted(expected)}"
            )
        for key, choices in _CHOICES.items():
            if entry[key] not in choices:
                raise ConfigError(f"rules.json: rule '{name}': {key}={entry[key]!r} not in {choices}")
        entry = dict(
            entry, pad_value=float("nan") if entry["pad_value"] is None else float(entry["pad_value"])
        )
        out[name] = Rule(name=name, **entry)
    return out


def list_rules() -> list[str]:
    """Rule-set names, default first."""
    names = list(rule_sets())
    return [DEFAULT_RULE] + [n for n in names if n != DEFAULT_RULE]


def get_rule(rule: str | Rule) -> Rule:
    """The :class:`Rule` named ``rule`` (a :class:`Rule` is returned as is)."""
    if isinstance(rule, Rule):
        return rule
    sets = rule_sets()
    key = str(rule).strip().lower()
    if key not in sets:
        raise UnknownNameError("rule", rule, sets)
    return sets[key]
