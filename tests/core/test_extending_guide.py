"""docs/extending.md, verified: its worked enhancer, denoiser, tracker, benchmark format and bench part
are added as the guide says (its code blocks, verbatim, as modules and table rows) and pass the
generated family-table and bench-part tests; its worked rule set scores a run in ``eval`` and ``report``.

Each block starts with a comment naming its file (``# enhancers/logcurve.py``) or its row
(``# enhancers/family.py, one row``). The modules are loaded from a temporary folder under the names
the rows give them; the rows go into the real tables for the test only (restored afterwards), and the
tracker's preset file is read from the temporary folder.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import sys
from pathlib import Path

import pytest

from tests.core import test_family_tables as generated

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "extending.md"
#: file named in the guide -> the module name it is installed as.
MODULES = {
    "enhancers/logcurve.py": "nighttrack.enhancers.logcurve",
    "nighttrack/denoisers/median.py": "nighttrack.denoisers.median",
    "trackers/siamrpn_small.py": "nighttrack.trackers.siamrpn_small",
}
#: the family file of each row block -> the module whose globals the row is written in.
FAMILIES = {
    "enhancers/family.py": "nighttrack.enhancers.family",
    "nighttrack/denoisers/family.py": "nighttrack.denoisers.family",
    "trackers/family.py": "nighttrack.trackers.family",
}


def _blocks() -> dict[str, str]:
    """``{first comment line: code}`` of every fenced block of the guide that starts with one."""
    text = GUIDE.read_text(encoding="utf-8")
    out = {}
    for body in re.findall(r"```(?:python|yaml)\n(.*?)```", text, flags=re.S):
        first, _, rest = body.partition("\n")
        if first.startswith("# "):
            out[first[2:].strip()] = rest
    return out


def _load(name: str, path: Path, monkeypatch) -> None:
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)
    spec.loader.exec_module(module)


@pytest.fixture
def guide_rows(tmp_path, monkeypatch):
    """Apply the guide's enhancer, denoiser and tracker examples; yields the (kind, name) rows added."""
    pytest.importorskip("nighttrack.trackers")
    blocks = _blocks()
    for file, name in MODULES.items():
        path = tmp_path / Path(file).name
        path.write_text(blocks[file], encoding="utf-8")
        _load(name, path, monkeypatch)
    preset_file = tmp_path / "siamrpn-small.yaml"
    preset_file.write_text(blocks["trackers/presets/siamrpn-small.yaml"], encoding="utf-8")
    added = []
    for family, module_name in FAMILIES.items():
        module = importlib.import_module(module_name)
        table = next(v for v in vars(module).values() if type(v).__name__ == "Registry")
        monkeypatch.setattr(table, "_entries", dict(table._entries))  # restored after the test
        before = set(table.names())
        exec(blocks[f"{family}, one row"], dict(vars(module)))  # noqa: S102 - the guide's own code
        (name,) = set(table.names()) - before
        if table.kind == "tracker":  # the guide's preset file, from the temporary folder
            entry = table._entries[name]
            table._entries[name] = dataclasses.replace(entry, presets=str(preset_file))
        added.append((table.kind, name))
    return added


def test_the_guides_examples_are_the_rows_it_names(guide_rows):
    assert guide_rows == [("enhancer", "logcurve"), ("denoiser", "median"), ("tracker", "siamrpn-small")]


def test_the_guides_examples_pass_the_generated_tests(guide_rows):
    from nighttrack.trackers import list_variants

    for kind, name in guide_rows:
        generated.test_row_data_is_consistent(kind, name)
        generated.test_every_row_rejects_a_misspelt_option_in_one_line_naming_the_right_one(kind, name)
        if kind == "tracker":
            generated.test_every_tracker_tracks_a_tiny_sequence(name)
            for variant in list_variants(name):
                generated.test_every_tracker_variant_builds_with_each_of_its_presets(name, variant)
        else:
            generated.test_every_stage_keeps_the_contract_on_a_tiny_crop(kind, name)


def test_the_guides_enhancer_works_from_the_command_line(guide_rows, tmp_path, capsys):
    from nighttrack.cli import main
    from tests.commands.bench_fixture import make_benchmark

    bench = make_benchmark(tmp_path, sequences=1, frames=3)
    argv = ["eval", "--tracker", "identity", "--enhancer", "logcurve", "--benchmark", str(bench),
            "--results", str(tmp_path / "r"), "--workers", "1", "--no-report"]  # fmt: skip
    assert main([*argv, "--enhancer-option", "strength=4"]) == 0, capsys.readouterr().err
    assert main([*argv, "--enhancer-option", "strenght=4"]) == 2
    err = capsys.readouterr().err
    assert "enhancer logcurve options: unknown option strenght (did you mean 'strength'?)" in err


def test_the_guides_rule_set_works_in_eval_and_report(tmp_path, monkeypatch, capsys):
    import json

    from nighttrack import rules as R
    from nighttrack.cli import main
    from tests.commands.bench_fixture import make_benchmark

    text = GUIDE.read_text(encoding="utf-8")
    (block,) = re.findall(r"```json\n(.*?)```", text, flags=re.S)
    rules = json.loads(Path(R.__file__).with_name("rules.json").read_text(encoding="utf-8"))
    rules["rules"].update(json.loads(block))  # the guide's entry, added to rules.json (a copy)
    copy = json.dumps(rules)
    monkeypatch.setattr(R, "rule_sets", lambda: R.parse_rules(copy))
    (name,) = json.loads(block)
    assert R.get_rule(name).bad_prediction == "error"
    bench, res = make_benchmark(tmp_path, sequences=1, frames=3), tmp_path / "r"
    argv = ["eval", "--tracker", "identity", "--benchmark", str(bench), "--results", str(res),
            "--workers", "1", "--no-plots", "--rule", name]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    assert (
        main(["report", "--results", str(res), "--benchmark", str(bench), "--rule", name, "--no-plots"]) == 0
    )
    assert name in capsys.readouterr().out


@pytest.fixture
def guide_format(tmp_path, monkeypatch):
    """Apply the guide's benchmark-format example (reader file + one FORMATS row); yields the row name."""
    from nighttrack.benchmarks import family

    blocks = _blocks()
    path = tmp_path / "got10k.py"
    path.write_text(blocks["benchmarks/got10k.py"], encoding="utf-8")
    spec = importlib.util.spec_from_file_location("nighttrack.benchmarks.got10k", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)
    monkeypatch.setattr(family.FORMATS, "_entries", dict(family.FORMATS._entries))  # restored afterwards
    before = set(family.FORMATS.names())
    exec(blocks["benchmarks/family.py, one row"], dict(vars(family)))  # noqa: S102 - the guide's own code
    (name,) = set(family.FORMATS.names()) - before
    return name


def test_the_guides_benchmark_format_passes_the_generated_tests(guide_format, tmp_path):
    from nighttrack.benchmarks import load_benchmark

    assert guide_format == "got10k"
    generated.test_every_benchmark_format_row_is_consistent(guide_format)
    (tmp_path / "s").mkdir()
    generated.test_every_benchmark_format_reads_its_sample(guide_format, tmp_path / "s")
    (tmp_path / "none").mkdir()
    generated.test_a_folder_in_no_format_lists_what_each_row_looks_for(tmp_path / "none")
    bench = load_benchmark(generated.resolve("nighttrack.benchmarks.got10k:sample_got10k")(tmp_path / "b"))
    assert bench.layout == "got10k" and bench.names() == ["seq_a", "seq_b"]


def test_the_guides_python_blocks_have_no_undefined_names():
    """Each block, checked by ruff's pyflakes rules (a renamed class in an example is an F821)."""
    import shutil
    import subprocess

    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).is_file():
        pytest.skip("ruff not installed")
    for title, code in _blocks().items():
        if not title.endswith(".py"):
            continue  # a row block is written in its family file's globals
        result = subprocess.run(
            [ruff, "check", "--no-cache", "--select", "F", "--stdin-filename", Path(title).name, "-"],
            input=code, capture_output=True, text=True, check=False,
        )  # fmt: skip
        assert result.returncode == 0, f"docs/extending.md, block {title}: {result.stdout}"


def test_the_guides_bench_part_passes_the_generated_tests(tmp_path, monkeypatch, capsys):
    from nighttrack.commands import bench_parts
    from tests.commands import test_bench_parts as generated_parts

    blocks = _blocks()
    path = tmp_path / "gamma_lut.py"
    path.write_text(blocks["nighttrack/commands/bench_parts/gamma_lut.py"], encoding="utf-8")
    _load("nighttrack.commands.bench_parts.gamma_lut", path, monkeypatch)
    monkeypatch.setattr(bench_parts, "PARTS", dict(bench_parts.PARTS))  # restored after the test
    exec(blocks["nighttrack/commands/bench_parts/__init__.py, one row"], vars(bench_parts))  # noqa: S102
    assert "gamma-lut" in bench_parts.PARTS
    generated_parts.test_every_part_has_help_a_parser_and_smoke_arguments("gamma-lut", capsys)
    generated_parts.test_every_part_runs_on_its_smoke_arguments_and_writes_json("gamma-lut", tmp_path, capsys)
    result = bench_parts.run_part("gamma-lut", ["--size", "16", "--repeats", "1", "--warmup", "0"])
    assert result["max_diff_levels"] <= 1 and result["ratio"] > 0
