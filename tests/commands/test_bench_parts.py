"""``nighttrack bench --part``: every row of the parts table builds its parser, runs on its tiny
``SMOKE`` arguments and writes its JSON with the machine header; misuse is one line."""

from __future__ import annotations

import json
import logging

import pytest

from nighttrack.cli import main
from nighttrack.commands.bench_parts import PARTS, part_module, part_parser, run_part


@pytest.mark.parametrize("name", list(PARTS))
def test_every_part_has_help_a_parser_and_smoke_arguments(name, capsys):
    module = part_module(name)
    assert module.HELP and "\n" not in module.HELP
    with pytest.raises(SystemExit) as exc:
        part_parser(name).parse_args(["--help"])
    assert exc.value.code == 0 and f"nighttrack bench --part {name}" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        part_parser(name).parse_args(["--no-such-option"])
    assert exc.value.code == 2
    assert module.SMOKE is None or isinstance(module.SMOKE, list)


def _runs_here(name: str) -> bool:
    try:
        return part_module(name).SMOKE is not None
    except ModuleNotFoundError:
        return True  # a row without its module fails here as well as in the test above


@pytest.mark.parametrize("name", [n for n in PARTS if _runs_here(n)])
def test_every_part_runs_on_its_smoke_arguments_and_writes_json(name, tmp_path, capsys):
    out = tmp_path / "part.json"
    level = logging.getLogger("nighttrack").level
    result = run_part(name, [*part_module(name).SMOKE, "--json", str(out)])
    assert logging.getLogger("nighttrack").level == level, "a part leaves the log level as it found it"
    text = capsys.readouterr().out
    assert text.startswith("CPU: ") and f"wrote {out}" in text
    saved = json.loads(out.read_text())
    assert saved["part"] == name and saved["machine"]["cpu_model"] == result["machine"]["cpu_model"]
    assert set(saved) - {"part", "machine"}, "a part returns its measurements"


def test_bench_part_misuse_is_one_line(capsys):
    assert main(["bench", "--part"]) == 2
    assert "name a part" in capsys.readouterr().err
    assert main(["bench", "--part", "trakers"]) == 2
    assert "did you mean 'trackers'" in capsys.readouterr().err
    assert main(["bench", "--frames", "3", "--part", "ope"]) == 2
    err = capsys.readouterr().err
    assert "--frames is an option of the chain timing" in err and len(err.strip().splitlines()) == 1
    assert main(["bench", "--part", "ope", "--repeats", "0"]) == 2
    assert "--repeats must be at least 1" in capsys.readouterr().err
