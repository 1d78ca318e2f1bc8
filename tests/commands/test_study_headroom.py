"""``nighttrack study headroom``: the oracle conditions, run and scored against the night frames."""

from __future__ import annotations

import json

import pytest
from nighttrack.synthdark import generate as gen

from nighttrack.cli import main

pytest.importorskip("nighttrack.trackers")


def test_study_headroom_tiny(tmp_path, capsys):
    from nighttrack.benchmarks import evaluate_tracker, load_benchmark

    bench = gen.generate_benchmark(tmp_path / "sd", sequences=2, frames=6, seed=0, size=(160, 90))
    res, out = tmp_path / "res", tmp_path / "h"
    argv = ["study", "headroom", str(bench), "--tracker", "siamrpnpp", "--variant", "alex-narrow",
            "--enhancer", "gamma", "--conditions", "clean", "luma", "--results", str(res), "--out", str(out),
            "--workers", "1", "--executor", "serial", "--bootstrap", "200"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "ΔAUC % [95% CI]" in text and "its luma with the night frame's chroma" in text
    assert (bench / "clean" / "data_seq").is_dir() and (out / "frames" / "luma" / "anno").is_dir()
    record = json.loads((out / "headroom.json").read_text())
    assert [r["condition"] for r in record["rows"]] == ["night", "clean", "luma"]
    night, clean = record["rows"][0], record["rows"][1]
    assert night["gain"]["auc"] is None
    ev = evaluate_tracker(load_benchmark(bench), res, record["run"])
    assert night["auc"] == pytest.approx(ev.success_auc, abs=1e-12)
    assert clean["benchmark"] == "sd-clean"  # each condition its own results folder
    assert clean["gain"]["auc"]["estimate"] == pytest.approx(
        (clean["auc"] - night["auc"]) / night["auc"] * 100
    )
    assert main(argv) == 0  # a rerun reuses frames and results
    assert capsys.readouterr().out.count("0 run, 2 already done") == 3


def test_study_headroom_needs_a_synthdark_benchmark(tmp_path, capsys):
    assert main(["study", "headroom", str(tmp_path), "--enhancer", "gamma"]) == 2
    err = capsys.readouterr().err
    assert "synthdark.json: not found" in err and len(err.strip().splitlines()) == 1


#: The run options each study had before they came from run_options.add_run_arguments, with defaults.
RUN_OPTIONS = {"--results": "results", "--overwrite": False, "--workers": 2, "--threads": 1,
               "--executor": "process", "--scheduler": None, "--rule": "pysot", "--bootstrap": 10_000,
               "--bootstrap-seed": 0, "--progress": None, "--out": None}  # fmt: skip
STUDY_OPTIONS = {
    "headroom": {**RUN_OPTIONS, "--seed": 0},
    "light": {**RUN_OPTIONS, "--run-seed": 0, "--seed": 0, "--no-plots": False, "--sequences": None},
}


@pytest.mark.parametrize("study", STUDY_OPTIONS)
def test_both_studies_keep_their_run_options_and_defaults(study, capsys):
    import argparse

    from nighttrack.commands import study as study_command
    from nighttrack.commands.names import DEFAULT_RULE

    with pytest.raises(SystemExit):
        main(["study", study, "--help"])
    text = capsys.readouterr().out
    root = argparse.ArgumentParser()
    study_command.add_arguments(root)
    sub = next(a for a in root._actions if isinstance(a, argparse._SubParsersAction)).choices[study]
    actions = {s: a for a in sub._actions for s in a.option_strings}
    for flag, default in STUDY_OPTIONS[study].items():
        assert flag in text and flag in actions, flag
        expected = DEFAULT_RULE if flag == "--rule" else default
        assert actions[flag].default == expected or str(actions[flag].default) == expected, flag
    assert "--no-report" not in actions  # a study always writes its table
    assert ("--no-plots" in actions) == (study == "light")  # headroom draws no plot
