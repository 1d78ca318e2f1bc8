#!/usr/bin/env python3
"""Check nighttrack's layer contract on the import graph: kernel < plug-ins < app, and no import circle.

``pyproject.toml`` maps several folders into the one ``nighttrack`` package (``trackers/`` is
``nighttrack.trackers``, ...), so tools that walk one package folder (import-linter, grimp) do not see
the edges between them. This script reads that ``package-dir`` table, parses every module with
:mod:`ast` (nothing is imported) and checks each ``import`` statement, at module level or inside a
function, against the contract:

* **kernel**: ``nighttrack.*`` except the plug-ins and the app. It imports no plug-in and no app
  module, with one exception: inside a function it may import a plug-in's *root* package
  (``from nighttrack.enhancers import build_enhancer``), which holds that plug-in's lazy registry and
  its public API. A plug-in's internal modules (``nighttrack.trackers.siamrpn``) and module-level imports of
  any plug-in are forbidden; they would make the kernel load plug-ins at import time or depend on
  their internals.
* **plug-ins**: ``nighttrack.trackers``, ``nighttrack.enhancers``, ``nighttrack.benchmarks``,
  ``nighttrack.synthdark`` and ``nighttrack.denoisers``. Each may import the kernel and itself, never another
  plug-in (not even lazily: what two plug-ins share belongs in the kernel, or the app wires them) and
  never the app.
* **app**: ``nighttrack.commands``, ``nighttrack.reports`` (tables, plots, figures, HTML pages),
  ``nighttrack.cli``, ``nighttrack.__main__``. It may import anything.
* **no cycles**: the module graph, lazy imports included, has no circle. A function-level import hides
  a circle from Python's import machinery but not from the design, so it counts here too.

``if TYPE_CHECKING:`` imports count as module-level imports. Registry entries are strings
(``"nighttrack.enhancers.dce:build"``), not imports, so the registry itself adds no edge.

Usage::

    python scripts/check_layers.py            # prints one line per broken rule; exit status 1 if any
    python scripts/check_layers.py --edges    # also lists every edge between two layers or plug-ins
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

#: The top-level package every checked module belongs to.
TOP = "nighttrack"
#: The app layer: command-line commands and entry points.
APP = ("nighttrack.commands", "nighttrack.reports", "nighttrack.cli", "nighttrack.__main__")
#: The plug-in packages; each is independent of the others.
PLUGINS = (
    "nighttrack.trackers",
    "nighttrack.enhancers",
    "nighttrack.benchmarks",
    "nighttrack.synthdark",
    "nighttrack.denoisers",
)
#: Rank of each layer: an import may only point to the same or a lower rank (plus the kernel's
#: lazy root import of a plug-in, see the module docstring).
RANK = {"kernel": 0, "plugin": 1, "app": 2}


@dataclass(frozen=True)
class Edge:
    """One import statement from module ``src`` to module ``dst``."""

    src: str
    dst: str
    path: Path
    line: int
    lazy: bool  # inside a function body


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def component(module: str) -> str:
    """``"app"``, the plug-in package the module belongs to, or ``"kernel"``."""
    if any(_within(module, a) for a in APP):
        return "app"
    for plugin in PLUGINS:
        if _within(module, plugin):
            return plugin
    return "kernel"


def layer(module: str) -> str:
    """``"kernel"``, ``"plugin"`` or ``"app"``."""
    comp = component(module)
    return comp if comp in ("kernel", "app") else "plugin"


def package_dirs(root: Path) -> dict[str, Path]:
    """The ``[tool.setuptools] package-dir`` table of ``root/pyproject.toml``: package name -> folder."""
    text = (root / "pyproject.toml").read_text(encoding="utf-8")
    try:
        import tomllib
    except ImportError:  # Python 3.10: the one inline table we need is simple enough to read by hand
        match = re.search(r"^package-dir\s*=\s*\{(.*?)\}", text, re.M | re.S)
        table = dict(re.findall(r'"([^"]+)"\s*=\s*"([^"]+)"', match.group(1))) if match else {}
    else:
        table = tomllib.loads(text).get("tool", {}).get("setuptools", {}).get("package-dir", {})
    if not table:
        raise SystemExit(f"{root / 'pyproject.toml'}: no [tool.setuptools] package-dir table")
    return {name: root / folder for name, folder in table.items() if _within(name, TOP)}


def discover(root: Path) -> dict[str, Path]:
    """Module name -> source file for every module of the mapped packages (folders with ``__init__.py``)."""
    mapping = package_dirs(root)
    modules: dict[str, Path] = {}
    # The longest package names last, so a folder mapped on its own wins over its parent's walk.
    for package, folder in sorted(mapping.items(), key=lambda kv: kv[0].count(".")):
        if not (folder / "__init__.py").is_file():
            continue
        for file in sorted(folder.rglob("*.py")):
            parts = list(file.relative_to(folder).with_suffix("").parts)
            if any(not (folder.joinpath(*parts[:i]) / "__init__.py").is_file() for i in range(len(parts))):
                continue  # a loose folder (fixtures, presets), not a subpackage
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join([package, *parts])] = file
    return modules


class _Imports(ast.NodeVisitor):
    """Collects ``(module, names, line, lazy)`` for each import statement of one module."""

    def __init__(self) -> None:
        self.found: list[tuple[str, int, list[str], int, bool]] = []
        self._depth = 0

    def _function(self, node: ast.AST) -> None:
        self._depth += 1
        self.generic_visit(node)
        self._depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _function

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self.found.append((alias.name, 0, [], node.lineno, self._depth > 0))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        names = [a.name for a in node.names]
        self.found.append((node.module or "", node.level, names, node.lineno, self._depth > 0))


def _resolve(module: str, is_package: bool, target: str, level: int) -> str:
    if not level:
        return target
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def edges(root: Path, modules: dict[str, Path] | None = None) -> Iterator[Edge | tuple[Path, int, str]]:
    """Every import edge between two known modules; an unknown ``nighttrack`` module yields an error tuple."""
    modules = discover(root) if modules is None else modules
    for src, path in sorted(modules.items()):
        visitor = _Imports()
        visitor.visit(ast.parse(path.read_text(encoding="utf-8"), str(path)))
        for target, level, names, line, lazy in visitor.found:
            base = _resolve(src, path.name == "__init__.py", target, level)
            if not _within(base, TOP):
                continue
            if level == 0 and not names:  # import a.b.c: a.b.c itself must be a module
                dsts = [base]
            else:  # from a.b import c: the submodule a.b.c if there is one, else a.b
                dsts = [f"{base}.{n}" if f"{base}.{n}" in modules else base for n in names]
            for dst in dict.fromkeys(dsts):
                if dst not in modules:
                    yield (path, line, f"{src} imports {base}, which is not a module of the package")
                elif dst != src:
                    yield Edge(src, dst, path, line, lazy)


def broken(edge: Edge) -> str | None:
    """Why ``edge`` breaks the layer contract, or ``None`` when it is allowed."""
    src, dst = component(edge.src), component(edge.dst)
    if src == dst or src == "app":
        return None
    if dst == "app":
        return f"{layer(edge.src)} must not import the app"
    if src == "kernel":
        if dst == edge.dst and edge.lazy:
            return None  # the plug-in's root (registry + public API), inside a function
        if edge.lazy:
            return f"kernel may import only the root of a plug-in ({dst}), not its internals"
        return "kernel may import a plug-in only inside a function, through its root (registry)"
    if dst != "kernel":
        return f"plug-in {src} must not import plug-in {dst}"
    return None


def cycles(all_edges: Iterable[Edge]) -> list[list[str]]:
    """The import circles: each strongly connected component of two or more modules, sorted."""
    graph: dict[str, set[str]] = {}
    for e in all_edges:
        graph.setdefault(e.src, set()).add(e.dst)
        graph.setdefault(e.dst, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:  # Tarjan; the graph has a few hundred nodes, recursion is fine
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            scc = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                scc.append(top)
                if top == node:
                    break
            if len(scc) > 1:
                found.append(sorted(scc))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)


def check(root: Path) -> list[str]:
    """One line per problem: a broken layer rule (``file:line: src -> dst: why``) or an import circle."""
    root = Path(root)
    problems: list[str] = []
    graph: list[Edge] = []
    for item in edges(root):
        if isinstance(item, tuple):
            path, line, why = item
            problems.append(f"{path.relative_to(root)}:{line}: {why}")
            continue
        graph.append(item)
        why = broken(item)
        if why:
            problems.append(f"{item.path.relative_to(root)}:{item.line}: {item.src} -> {item.dst}: {why}")
    for scc in cycles(graph):
        members = set(scc)
        links = sorted(
            {f"{e.src} -> {e.dst} ({e.path.relative_to(root)}:{e.line})" for e in graph if e.src in members}
            & {f"{e.src} -> {e.dst} ({e.path.relative_to(root)}:{e.line})" for e in graph if e.dst in members}
        )
        problems.append(f"import circle: {', '.join(scc)} via {'; '.join(links)}")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Print the problems (or ``layers: ok ...``); exit status 1 when there is any."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1], help="repository")
    parser.add_argument("--edges", action="store_true", help="list the edges between layers and plug-ins")
    args = parser.parse_args(argv)
    if args.edges:
        for e in edges(args.root):
            if isinstance(e, Edge) and component(e.src) != component(e.dst):
                kind = "lazy" if e.lazy else "module"
                print(f"{component(e.src)} -> {component(e.dst)}: {e.src} -> {e.dst} ({kind}, line {e.line})")
    problems = check(args.root)
    for line in problems:
        print(line)
    if problems:
        print(f"layers: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    modules = discover(args.root)
    print(f"layers: ok ({len(modules)} modules; kernel < plug-ins < app; plug-ins independent; no circle)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
