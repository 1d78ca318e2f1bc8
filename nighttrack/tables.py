"""Fixed-width text tables, as pysot prints them: the report, the comparison, the audit and the realism check.

Its own module (it imports nothing of the benchmarks) so that every table writer can use it without
importing the report, which imports the audit and the plots.
"""

from __future__ import annotations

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
