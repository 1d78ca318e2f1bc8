"""The docs check: links resolve, no file narrates how the project was developed, and the numbers the
README and docs state are the ones the named commands produce (the main table, the test count).

Fast by design: nothing here reruns a command. The main table is compared with the results file the
main command's report writes (committed under ``docs/results/main-command/``); the test count with the
number of tests this pytest run collected, when it collects the whole suite.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from tests.conftest import COLLECTED, REPO

# -- which files ---------------------------------------------------------------------------------------

#: Suffixes of the files that speak to users: docs, weights cards, scripts, code, presets.
TEXT_SUFFIXES = (".md", ".py", ".sh", ".yaml", ".yml", ".toml", ".cfg", ".txt")
#: Folders that never hold project text (a walk without git skips them).
SKIP_DIRS = {".git", ".venv", "results", "runs", "__pycache__", ".pytest_cache", ".ruff_cache", "build"}


def tracked_files() -> list[Path]:
    """The project's files: ``git ls-files`` where git knows the tree, else a walk of the folder."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True, timeout=30
        ).stdout.decode()
        files = [REPO / p for p in out.split("\0") if p]
    except (OSError, subprocess.SubprocessError):
        files = [p for p in REPO.rglob("*") if not SKIP_DIRS.intersection(p.relative_to(REPO).parts)]
    return sorted(p for p in files if p.is_file())


def text_files() -> list[Path]:
    return [p for p in tracked_files() if p.suffix in TEXT_SUFFIXES]


def markdown_files() -> list[Path]:
    return [p for p in tracked_files() if p.suffix == ".md"]


def rel(path: Path) -> str:
    """``path`` relative to the repository (as given when it lies outside)."""
    try:
        return path.resolve().relative_to(REPO.resolve()).as_posix()
    except ValueError:
        return str(path)


# -- development-history markers -----------------------------------------------------------------------

#: Phrases that narrate the project's development instead of describing the software: internal issue
#: numbers, numbered working sessions, which machine was lent for how long, who worked on it. Tight on
#: purpose: "session" alone is a legitimate word (ONNX Runtime sessions), so only these phrases count.
HISTORY_MARKERS: dict[str, re.Pattern[str]] = {
    name: re.compile(pattern, re.I)
    for name, pattern in {
        "internal issue number": r"\b(?:github\s+)?issues?\s+#?\d+",
        "numbered working session": r"\b\d+(?:st|nd|rd|th)\s+session\b",
        "working session": r"\b(?:this|that|next|previous|earlier|later)\s+session(?:'s|s)?\b"
        r"(?!\.run|\s*=)",
        "session that did something": r"\bsessions?\s+(?:that|which)\s+(?:trained|wrote|ran|measured)",
        "lent machine": r"\blent\s+(?:a|the|one)\s+(?:gpu|machine|device)",
        "device time": r"\b(?:minutes|seconds)\s+of\s+(?:device|gpu|machine)\s+time\b|\bdevice\s+time\b",
        "helpers at work": r"\bhelpers?(?:'s)?\s+(?:jobs?|engineers?|sessions?|branch(?:es)?)\b",
        "engineers' jobs": r"\b(?:engineers|people)'?\s+(?:jobs|sharing)\b"
        r"|\bshared\s+by\s+(?:about\s+)?\w+\s+people\b",
    }.items()
}
#: This file names the patterns; it is checked by the pattern tests below instead.
MARKER_EXEMPT = {"tests/core/test_docs.py"}


def history_hits(text: str) -> list[tuple[int, str, str]]:
    """``(line number, marker name, the matching text)`` for every marker in ``text``."""
    hits = []
    for number, line in enumerate(text.splitlines(), 1):
        for name, pattern in HISTORY_MARKERS.items():
            m = pattern.search(line)
            if m:
                hits.append((number, name, m.group(0)))
    return hits


@pytest.mark.parametrize(
    "text",
    [
        "as issue " + "13 asked",
        "GitHub issue " + "11, part 1",
        "in the 21" + "st session",
        "For a sess" + "ion lent a GPU",
        "15 minutes of dev" + "ice time",
        "shared with four hel" + "per jobs",
        "this machine had 2 cores shared by about six peo" + "ple",
        "in the runs of this sess" + "ion",
    ],
)
def test_history_markers_catch_development_narration(text):
    assert history_hits(text), text


@pytest.mark.parametrize(
    "text",
    [
        "the networks run as ONNX Runtime sessions",
        "each export opens a session per input size",
        "session = _session(path, threads=1)",
        "outs = session.run(None, feeds)",
        "(the first one's H and W choose the session)",
        "a one-line error naming the file; see the issue tracker",
        "from .helpers import make_data_seq",
        "vision4robotics/LDEnhancer#4 confirms it",
        "27 minutes of one CPU thread",
        "color:#222;padding:0",
    ],
)
def test_history_markers_leave_legitimate_words_alone(text):
    assert not history_hits(text), history_hits(text)


def test_no_file_narrates_the_development():
    found = []
    for path in text_files():
        if rel(path) in MARKER_EXEMPT:
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        found += [f"{rel(path)}:{n}: {name}: {match!r}" for n, name, match in history_hits(text)]
    assert not found, "development history in the project's text:\n" + "\n".join(found)


# -- relative links --------------------------------------------------------------------------------------

FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
CODE_SPAN = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", r"\1", heading).strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = FENCE.sub("", path.read_text(encoding="utf-8"))
    seen: dict[str, int] = {}
    out = set()
    for heading in HEADING.findall(text):
        slug = github_anchor(heading)
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def relative_links(path: Path) -> list[str]:
    text = CODE_SPAN.sub("", FENCE.sub("", path.read_text(encoding="utf-8")))
    return [t for t in LINK.findall(text) if "://" not in t and not t.startswith("mailto:")]


def broken_links(path: Path) -> list[str]:
    bad = []
    for target in relative_links(path):
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else (path.parent / file_part).resolve()
        if not dest.exists():
            bad.append(f"{rel(path)}: {target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor.lower() not in anchors(dest):
            bad.append(f"{rel(path)}: {target}: no heading with that anchor in {dest.name}")
    return bad


def test_link_checker_finds_a_broken_link(tmp_path):
    (tmp_path / "b.md").write_text("# Title here\n\n## Second part\n")
    page = tmp_path / "a.md"
    page.write_text(
        "[ok](b.md) [ok too](b.md#second-part) ![img](b.md) [web](https://x.org/y) `[code](nope.md)`\n"
        "[gone](missing.md) [bad anchor](b.md#third-part)\n```\n[fenced](nope.md)\n```\n"
    )
    bad = broken_links(page)
    assert len(bad) == 2 and "missing.md" in bad[0] and "third-part" in bad[1]


def test_no_broken_relative_links():
    bad = [b for path in markdown_files() for b in broken_links(path)]
    assert not bad, "broken relative links:\n" + "\n".join(bad)


# -- the README's test count -----------------------------------------------------------------------------

TEST_COUNT = re.compile(r"\b(\d{1,3}(?:,\d{3})*|\d+)\s+tests\b")


def stated_test_counts() -> list[tuple[str, int]]:
    out = []
    for path in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        if path.is_file():
            text = path.read_text(encoding="utf-8")
            out += [(rel(path), int(m.replace(",", ""))) for m in TEST_COUNT.findall(text)]
    return out


def test_stated_test_count_is_the_collected_count():
    if not COLLECTED["whole_suite"]:
        pytest.skip("the test count is checked when the whole suite is collected (pytest tests/)")
    wrong = [f"{where}: states {n} tests" for where, n in stated_test_counts() if n != COLLECTED["count"]]
    assert not wrong, f"the suite collects {COLLECTED['count']} tests:\n" + "\n".join(wrong)


# -- the main table: the numbers the main command prints --------------------------------------------------

#: ``<!-- checked-table: docs/results/main-command/report.json runs=A,B,C -->`` before a Markdown table:
#: each body row is run A, B, C of that report.json (what `nighttrack report --format json` and `eval`
#: write), and every score cell must show that run's value to 3 decimals (and its Δ % against the first
#: row, when the cell gives one, as the report's comparison computes it).
CHECKED_TABLE = re.compile(r"<!--\s*checked-table:\s*(\S+)\s+runs=(\S+)\s*-->\s*\n((?:\|.*\|\s*\n?)+)")
SCORE_COLUMNS = (("norm", "norm_precision_20"), ("p@20", "precision_20"), ("auc", "success_auc"))
NUMBER = re.compile(r"(?<![\d.])([01]\.\d{3})(?!\d)")
GAIN = re.compile(r"\(\s*([+\-−]\d+(?:\.\d+)?)\s*%")


def score_key(header: str) -> str | None:
    h = header.lower()
    return next((key for word, key in SCORE_COLUMNS if word in h), None)


def checked_tables(path: Path) -> list[tuple[Path, list[str], list[list[str]]]]:
    text = path.read_text(encoding="utf-8")
    out = []
    for m in CHECKED_TABLE.finditer(text):
        lines = m.group(3).strip().splitlines()
        rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines]
        body = [r for r in rows[1:] if not all(set(c) <= set("-: ") for c in r)]
        out.append((REPO / m.group(1), m.group(2).split(","), [rows[0], *body]))
    return out


def table_errors(source: Path, runs: list[str], table: list[list[str]]) -> list[str]:
    from nighttrack.reports.compare import gain_percent

    if not source.is_file():
        return [f"{rel(source)}: not found"]
    report = json.loads(source.read_text(encoding="utf-8"))
    header, body = table[0], table[1:]
    errors = []
    if len(body) != len(runs):
        errors.append(f"{len(body)} rows for {len(runs)} runs")
    for run, row in zip(runs, body):
        if run not in report:
            errors.append(f"{run}: not in {source.name} (runs: {', '.join(report)})")
            continue
        for column, cell in zip(header, row):
            key = score_key(column)
            if key is None:
                continue
            shown = NUMBER.search(cell)
            if not shown:
                errors.append(f"{run}, {column}: no 3-decimal score in {cell!r}")
                continue
            value = report[run][key]
            if shown.group(1) != f"{value:.3f}":
                errors.append(f"{run}, {column}: shows {shown.group(1)}, {source.name} has {value:.3f}")
            gain = GAIN.search(cell)
            if gain:
                base = report[runs[0]][key]
                text = gain.group(1).replace("−", "-")
                decimals = len(text.partition(".")[2])
                expected = gain_percent(base, value)
                if expected is None or f"{float(text):+.{decimals}f}" != f"{expected:+.{decimals}f}":
                    given = "none" if expected is None else f"{expected:+.{decimals}f}"
                    errors.append(f"{run}, {column}: shows {text} %, the report gives {given} %")
    return errors


def test_table_check_catches_a_stale_number(tmp_path):
    report = {
        "a": {"success_auc": 0.0921, "precision_20": 0.137, "norm_precision_20": 0.039},
        "b": {"success_auc": 0.2751, "precision_20": 0.492, "norm_precision_20": 0.329},
    }
    source = tmp_path / "report.json"
    source.write_text(json.dumps(report))
    header = ["Run", "Prec. (P@20)", "Succ. (AUC)", "Norm. P@20"]
    alone = ["alone", "0.137", "0.092", "0.039"]
    good = [header, alone, ["+ DCE++", "0.492 (+259 %)", "0.275 (+199 %)", "0.329"]]
    assert table_errors(source, ["a", "b"], good) == []
    stale = [header, good[1], ["+ DCE++", "0.492 (+259 %)", "0.305 (+232 %)", "0.329"]]
    errors = table_errors(source, ["a", "b"], stale)
    assert len(errors) == 2 and "shows 0.305" in errors[0] and "+232" in errors[1]


def test_readme_and_results_show_the_main_table_the_main_command_writes():
    tables = [t for name in ("README.md", "docs/results.md") for t in checked_tables(REPO / name)]
    for name in ("README.md", "docs/results.md"):
        assert checked_tables(REPO / name), f"{name}: no <!-- checked-table: ... --> before the main table"
    errors = [f"{rel(src)}: {e}" for src, runs, table in tables for e in table_errors(src, runs, table)]
    assert not errors, "main-table numbers the main command's results no longer give:\n" + "\n".join(errors)
