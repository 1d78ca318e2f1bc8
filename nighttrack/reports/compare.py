"""The with/without-a-stage view (CGDenoiser Table I): scores and relative gains Δ%.

Δ% = (stage - base) / base * 100, computed from the 3-decimal rounded values, as the papers do
(shared/specs/benchmarks.md §3.5). With ``resamples`` > 0 each gain also gets its 95 % paired bootstrap
interval over sequences, from the full-precision per-sequence scores (``nighttrack.bootstrap``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from nighttrack.benchmarks.benchmark import Benchmark, load_benchmark
from nighttrack.benchmarks.evaluation import TrackerEval
from nighttrack.bootstrap import paired_bootstrap, record_interval_text
from nighttrack.errors import InputContractError, UnknownNameError
from nighttrack.io import atomic_write_json, atomic_write_text
from nighttrack.rules import Rule, get_rule
from nighttrack.tables import DECIMALS, text_table

from .report import Report, evaluate_all

#: Scores compared, with their table headers.
SCORES = {"precision_20": "Prec.", "success_auc": "Succ.", "norm_precision_20": "Norm.P"}


def gain_percent(base: float, value: float, decimals: int = DECIMALS) -> float | None:
    """Relative gain in percent from the values rounded to ``decimals`` (``None`` when base rounds to 0)."""
    b, v = round(base, decimals), round(value, decimals)
    return None if b == 0 else (v - b) / b * 100.0


@dataclass
class Comparison:
    """A base tracker against one or more variants of it (with an extra stage).

    Attributes:
        base: the base tracker's name.
        stages: the variants' names, in the order given.
        evals: name -> scores for ``base`` and each stage variant.
        labels: name -> display label.
        intervals: stage name -> score key -> :meth:`PairedBootstrap.to_dict` of its gain over the base
            (empty: no intervals).
        bootstrap: ``{"resamples": B, "seed": s}`` of the intervals (empty without).
        files: files written by :meth:`write`.
    """

    base: str
    stages: list[str]
    evals: dict[str, TrackerEval]
    labels: dict[str, str] = field(default_factory=dict)
    intervals: dict[str, dict[str, dict]] = field(default_factory=dict)
    bootstrap: dict[str, int] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    def label(self, name: str) -> str:
        return self.labels.get(name, name)

    def rows(self) -> list[dict]:
        """Per tracker (base first): scores, ``d_<score>`` gains in percent (``None`` for the base) and,
        with intervals, ``ci_<score>`` (the bootstrap record; ``None`` for the base)."""
        base = self.evals[self.base]
        out = []
        for name in [self.base, *self.stages]:
            ev = self.evals[name]
            row: dict = {"tracker": name, "label": self.label(name)}
            for key in SCORES:
                row[key] = getattr(ev, key)
                row[f"d_{key}"] = (
                    None if name == self.base else gain_percent(getattr(base, key), getattr(ev, key))
                )
                if self.intervals:
                    row[f"ci_{key}"] = self.intervals.get(name, {}).get(key)
            out.append(row)
        return out

    def table(self) -> str:
        """Text table in the paper's style: ``0.459 (+8.77%)``, or ``0.459 (+8.77% [+3.1, +14.2])``."""
        headers = ["Tracker", *SCORES.values()]
        body = []
        for row in self.rows():
            cells = [row["label"]]
            for key in SCORES:
                cell = f"{row[key]:.{DECIMALS}f}"
                if row[f"d_{key}"] is not None:
                    bounds = record_interval_text(row.get(f"ci_{key}"))
                    cell += f" ({row[f'd_{key}']:+.2f}%{' ' + bounds if bounds else ''})"
                cells.append(cell)
            body.append(cells)
        ev = self.evals[self.base]
        title = f"{self.label(self.base)} with and without a stage on {ev.benchmark} (rule {ev.rule})"
        if self.bootstrap:
            title += (
                f"; {len(ev.sequences)} sequences, 95% paired bootstrap CI over them, "
                f"{self.bootstrap['resamples']} resamples"
            )
        return text_table(headers, body, title=title)

    def to_dict(self) -> dict:
        """JSON-ready: ``base``, ``stages``, ``rows`` (see :meth:`rows`), with intervals ``bootstrap``."""
        out = {"base": self.base, "stages": list(self.stages), "rows": self.rows()}
        if self.bootstrap:
            out["bootstrap"] = {**self.bootstrap, "level": 0.95}
        return out

    def write(self, out: str | os.PathLike, plots: bool = True) -> list[Path]:
        """Write ``compare.txt``, ``compare.json`` and (with ``plots``) the dashed/solid plots."""
        out = Path(out)
        written = [atomic_write_text(out / "compare.txt", self.table() + "\n"),
                   atomic_write_json(out / "compare.json", self.to_dict())]  # fmt: skip
        if plots:
            from .plots import plot_comparison

            written += plot_comparison(self, out / "plots")
        self.files += written
        return written


def compare(
    report_or_results: Report | Mapping[str, TrackerEval] | str | os.PathLike,
    base_tracker: str,
    stage_tracker: str | Sequence[str],
    benchmark: Benchmark | str | os.PathLike | None = None,
    rule: str | Rule = "pysot",
    labels: Mapping[str, str] | None = None,
    out: str | os.PathLike | None = None,
    pad: bool = False,
    skip_bad: bool = False,
    plots: bool = True,
    resamples: int = 0,
    seed: int = 0,
) -> Comparison:
    """Compare ``base_tracker`` with ``stage_tracker`` (one name or several) and the gains in percent.

    Args:
        report_or_results: a :class:`Report`, a mapping name -> :class:`TrackerEval`, or a results root
            (then ``benchmark`` is required and the trackers are scored under ``rule``).
        base_tracker: the tracker without the stage (dashed in the plots).
        stage_tracker: the same tracker with the stage(s) (solid).
        labels: display names for the table and legends.
        out: write ``compare.txt``, ``compare.json`` and plots there.
        resamples: paired bootstrap resamples over sequences for each gain's 95 % interval (0: none).
        seed: seed of the resamples.

    Raises:
        UnknownNameError: a tracker that the report or results do not hold.
    """
    stages = [stage_tracker] if isinstance(stage_tracker, str) else list(stage_tracker)
    if not stages:
        raise InputContractError("compare: no stage tracker given")
    wanted = [base_tracker, *stages]
    if isinstance(report_or_results, Report):
        evals: Mapping[str, TrackerEval] = report_or_results.evals
    elif isinstance(report_or_results, Mapping):
        evals = report_or_results
    else:
        if benchmark is None:
            raise InputContractError("compare: a results folder needs benchmark=")
        if not isinstance(benchmark, Benchmark):
            benchmark = load_benchmark(benchmark, skip_bad=skip_bad)
        evals = evaluate_all(report_or_results, benchmark, wanted, get_rule(rule), pad, skip_bad)
    for name in wanted:
        if name not in evals:
            raise UnknownNameError("tracker", name, evals)
    comp = Comparison(base_tracker, stages, {n: evals[n] for n in wanted}, dict(labels or {}))
    if resamples > 0:
        base_seq = evals[base_tracker].sequence_scores()
        for name in stages:
            seq = evals[name].sequence_scores()
            comp.intervals[name] = {
                key: paired_bootstrap(
                    {n: v[key] for n, v in base_seq.items()}, {n: v[key] for n, v in seq.items()},
                    resamples, seed, what=f"{key} of {name} against {base_tracker}",
                ).to_dict()
                for key in SCORES
            }  # fmt: skip
        comp.bootstrap = {"resamples": resamples, "seed": seed}
    if out is not None:
        comp.write(out, plots=plots)
    return comp
