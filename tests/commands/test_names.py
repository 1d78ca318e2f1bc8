"""The names the command line offers come from their tables: family tables, preset files, rules.json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from nighttrack.cli import build_parser
from nighttrack.commands import names
from nighttrack.registry import Entry


def _options(parser, option: str, path: str = "") -> dict[str, object]:
    """``{"report": action, "figure curves": action, ...}``: ``option`` in every (sub)command."""
    import argparse

    out = {}
    for action in parser._actions:
        if option in action.option_strings:
            out[path.strip()] = action
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out.update(_options(sub, option, f"{path} {name}"))
    return out


def _choices(parser, command: str, option: str) -> tuple[str, ...]:
    return tuple(_options(parser, option)[command].choices)


def test_every_rule_of_rules_json_is_offered_by_every_command_that_scores():
    from nighttrack.rules import list_rules

    found = _options(build_parser(), "--rule")
    assert {"eval", "report", "ablate"} <= set(found) and any(c.startswith("figure") for c in found)
    for command, action in found.items():
        assert tuple(action.choices) == tuple(list_rules()), command


def test_a_rule_added_to_rules_json_is_accepted_by_report_and_figure(tmp_path, monkeypatch):
    from nighttrack import rules as R

    data = json.loads(Path(R.__file__).with_name("rules.json").read_text(encoding="utf-8"))
    data["rules"]["pysot-copy"] = dict(data["rules"]["pysot"])
    text = json.dumps(data)
    monkeypatch.setattr(R, "rule_sets", lambda: R.parse_rules(text))  # rules.json with one more rule
    parser = build_parser()
    args = parser.parse_args(["report", "--results", "r", "--benchmark", "b", "--rule", "pysot-copy"])
    assert args.rule == "pysot-copy"
    figure = [a for c, a in _options(parser, "--rule").items() if c.startswith("figure")]
    assert figure and all("pysot-copy" in a.choices for a in figure)


def test_help_lists_what_the_family_tables_hold(monkeypatch, capsys):
    from nighttrack.enhancers import ENHANCERS

    row = Entry("logcurve", "nighttrack.stage:build_identity", "a new row", kind="enhancer")
    monkeypatch.setitem(ENHANCERS._entries, "logcurve", row)  # as a row added by docs/extending.md
    monkeypatch.setenv("COLUMNS", "2000")  # no line breaks inside hyphenated names
    with pytest.raises(SystemExit):
        build_parser().parse_args(["eval", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for kind in ("tracker", "enhancer", "denoiser"):
        for name in names.plugin_names(kind):
            assert name in out, (kind, name)
    assert "logcurve" in out
    from nighttrack.trackers import list_variants

    assert all(v in out for v in list_variants("siamrpnpp"))


def test_building_the_parser_imports_neither_torch_nor_numpy():
    code = (
        "import sys; from nighttrack.cli import build_parser; build_parser(); "
        "print(sorted({'torch', 'numpy'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_train_tracker_offers_every_family_with_a_training_configuration():
    import argparse

    from nighttrack.trackers import TRACKERS, trainable_trackers
    from nighttrack.trackers.presets import train_yaml

    configs = train_yaml()["configs"]
    assert trainable_trackers() == [n for n in TRACKERS.names() if n in configs] and "siamrpnpp" in configs
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices["train"]
    train = next(a for a in sub._actions if isinstance(a, argparse._SubParsersAction)).choices["tracker"]
    name = next(a for a in train._actions if a.dest == "name")
    assert list(name.choices) == trainable_trackers()


def test_the_bootstrap_default_of_the_commands_is_the_kernels():
    from nighttrack.bootstrap import DEFAULT_RESAMPLES
    from nighttrack.commands.run_options import BOOTSTRAP_RESAMPLES

    assert BOOTSTRAP_RESAMPLES == DEFAULT_RESAMPLES
    found = _options(build_parser(), "--bootstrap")
    assert {"ablate", "report"} <= set(found)
    assert all(action.default == DEFAULT_RESAMPLES for action in found.values())
