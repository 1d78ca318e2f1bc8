"""Fixed-width text tables, as pysot prints them: the report, the comparison, the audit and the realism check.

Its own module (it imports nothing of the benchmarks) so that every table writer can use it without
importing the report, which imports the audit and the plots.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

#: Decimals printed in tables (pysot's ``{:.3f}``); JSON and CSV keep full precision.
DECIMALS = 3


def text_table(headers: Sequence[str], rows: Iterable[Sequence[str]], title: str = "") -> str:
    """A pysot-style fixed-width text table with ``|`` separators."""
    rows = [list(r) for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    line = "-" * (sum(widths) + 3 * len(widths) + 1)

    def fmt(cells: Sequence[str]) -> str:
        first = f"| {cells[0]:<{widths[0]}} |"
        return first + "".join(f" {c:>{w}} |" for c, w in zip(cells[1:], widths[1:]))

    out = ([title] if title else []) + [line, fmt(headers), line] + [fmt(r) for r in rows] + [line]
    return "\n".join(out)


#: LaTeX's special characters and what stands for each in text mode.
_LATEX = {
    "\\": r"\textbackslash{}",
    "{": r"\{",
    "}": r"\}",
    "$": r"\$",
    "&": r"\&",
    "%": r"\%",
    "#": r"\#",
    "_": r"\_",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}
_LATEX_RE = re.compile("|".join(re.escape(c) for c in _LATEX))


def latex_escape(text: str) -> str:
    """``text`` safe in LaTeX text mode: ``\\ { } $ & % # _ ~ ^`` escaped in one pass, line breaks as
    spaces (a name can never end a comment or a table row early)."""
    text = " ".join(str(text).splitlines())
    return _LATEX_RE.sub(lambda m: _LATEX[m.group(0)], text)
