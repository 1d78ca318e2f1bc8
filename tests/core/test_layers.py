"""scripts/check_layers.py: the layer contract (kernel < plug-ins < app, plug-ins apart, no circle)."""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def layers():
    spec = importlib.util.spec_from_file_location("check_layers", REPO / "scripts" / "check_layers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look the module up while the class is built
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


#: A tiny tree laid out like the project: two plug-in folders mapped into the package, and an app.
TREE = {
    "pyproject.toml": '[tool.setuptools]\npackage-dir = { "nighttrack" = "nighttrack", '
    '"nighttrack.trackers" = "trackers", "nighttrack.enhancers" = "enhancers" }\n',
    "nighttrack/__init__.py": "",
    "nighttrack/io.py": "import os\n",
    "nighttrack/pipe.py": """
        from . import io


        def build():
            from nighttrack.trackers import build_tracker  # lazy, through the plug-in's root: allowed

            return build_tracker()
    """,
    "nighttrack/commands/__init__.py": "",
    "nighttrack/commands/run.py": "from nighttrack.enhancers import dce\n"
    "from nighttrack.trackers import crop\n",
    "trackers/__init__.py": "from nighttrack.io import os\n\n\ndef build_tracker():\n    return None\n",
    "trackers/crop.py": "from . import build_tracker\n",
    "trackers/data/not_a_package.py": "import nighttrack.commands\n",  # no __init__.py: not a module
    "enhancers/__init__.py": "",
    "enhancers/dce.py": "from nighttrack.pipe import build\n",
}


def test_a_clean_tree_passes(layers, tmp_path):
    _write(tmp_path, TREE)
    assert "nighttrack.trackers.crop" in layers.discover(tmp_path)
    assert "nighttrack.trackers.data.not_a_package" not in layers.discover(tmp_path)
    assert layers.check(tmp_path) == []
    assert layers.main(["--root", str(tmp_path)]) == 0


def test_forbidden_edges_are_caught_one_line_each(layers, tmp_path, capsys):
    _write(tmp_path, TREE)
    _write(
        tmp_path,
        {
            # a plug-in importing another one, relatively and lazily: still an edge
            "trackers/crop.py": "def f():\n    from .. import enhancers\n",
            # the kernel: a plug-in at module level, a plug-in's internals lazily, and the app
            "nighttrack/io.py": "import os\nimport nighttrack.enhancers\n",
            "nighttrack/pipe.py": "def f():\n    from nighttrack.trackers.crop import f\n",
            "nighttrack/guess.py": "import nighttrack.cli_missing\n",
            "nighttrack/typing_only.py": """
                from typing import TYPE_CHECKING

                if TYPE_CHECKING:
                    from nighttrack.commands.run import dce
            """,
        },
    )
    problems = layers.check(tmp_path)
    expected = [
        "nighttrack/guess.py:1: nighttrack.guess imports nighttrack.cli_missing, which is not a module",
        "nighttrack/io.py:2: nighttrack.io -> nighttrack.enhancers: kernel may import a plug-in only inside",
        "nighttrack/pipe.py:2: nighttrack.pipe -> nighttrack.trackers.crop: kernel may import only the root",
        "nighttrack/typing_only.py:5: nighttrack.typing_only -> nighttrack.commands.run: kernel must not "
        "import the app",
        "trackers/crop.py:2: nighttrack.trackers.crop -> nighttrack.enhancers: plug-in nighttrack.trackers "
        "must not import plug-in nighttrack.enhancers",
    ]
    assert len(problems) == len(expected)
    for line, start in zip(sorted(problems), expected):
        assert line.startswith(start), line
    assert layers.main(["--root", str(tmp_path)]) == 1
    assert capsys.readouterr().out.count("\n") == len(expected)


def test_an_import_circle_is_caught_even_through_lazy_imports(layers, tmp_path):
    _write(tmp_path, TREE)
    _write(
        tmp_path,
        {
            "enhancers/a.py": "from .b import x\n",
            "enhancers/b.py": "x = 1\n\n\ndef f():\n    from .c import y\n",
            "enhancers/c.py": "from nighttrack.enhancers import a\n\ny = 2\n",
        },
    )
    (problem,) = layers.check(tmp_path)
    assert problem.startswith(
        "import circle: nighttrack.enhancers.a, nighttrack.enhancers.b, nighttrack.enhancers.c via "
    )
    assert "nighttrack.enhancers.b -> nighttrack.enhancers.c (enhancers/b.py:5)" in problem


def test_the_project_keeps_its_layers(layers):
    assert layers.check(REPO) == []


def test_the_layout_places_each_package_in_its_layer(layers):
    # OPE metrics and rule sets are the kernel's, reports the app's, SynthDark a plug-in of its own
    assert layers.layer("nighttrack.ope") == layers.layer("nighttrack.rules") == "kernel"
    assert layers.layer("nighttrack.reports.html") == "app"
    assert layers.component("nighttrack.synthdark.camera") == "nighttrack.synthdark"
    edge = layers.Edge("nighttrack.benchmarks.benchmark", "nighttrack.synthdark.cache", Path("b.py"), 1, True)
    assert layers.broken(edge) == "plug-in nighttrack.benchmarks must not import plug-in nighttrack.synthdark"
    edge = layers.Edge("nighttrack.pipeline", "nighttrack.reports", Path("p.py"), 1, True)
    assert layers.broken(edge) == "kernel must not import the app"


def test_the_kernel_scores_without_the_benchmarks_plug_in(layers):
    # the OPE metrics are the kernel's: no kernel module reaches into nighttrack.benchmarks, even lazily
    reach = [e for e in layers.edges(REPO) if isinstance(e, layers.Edge) and layers.layer(e.src) == "kernel"]
    assert reach and not [e for e in reach if layers.component(e.dst) == "nighttrack.benchmarks"]
