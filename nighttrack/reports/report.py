"""Reports over a results folder: ranked table (text, CSV, JSON, LaTeX), per-attribute tables, plots.

The JSON is one object keyed by tracker name; each value holds ``success_auc``, ``precision_20``,
``norm_precision_20``, ``success_curve`` (21), ``precision_curve`` (51), ``norm_precision_curve`` (51),
``frames``, ``fps``, ``rule``, ``benchmark``, ``sequences`` (per sequence ``success_auc``,
``precision_20``, ``norm_precision_20``, ``frames``) and, with attributes, ``attributes`` (per attribute
the same scores and curves plus ``n_sequences``, the count). Other tools read these names: keep them.
Tables print 3 decimals (pysot's ``{:.3f}``); JSON and CSV keep full precision.
"""

from __future__ import annotations

import csv
import io
import logging
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from nighttrack.benchmarks.audit import groundtruth_note
from nighttrack.benchmarks.benchmark import Benchmark, load_benchmark
from nighttrack.benchmarks.catalog import attribute_long_names
from nighttrack.benchmarks.evaluation import ALL, TrackerEval, evaluate_tracker
from nighttrack.errors import InputContractError, UnknownNameError
from nighttrack.io import atomic_write_json, atomic_write_text
from nighttrack.results import list_result_sequences, list_trackers, tracker_dir
from nighttrack.rules import Rule, get_rule
from nighttrack.tables import DECIMALS, latex_escape, text_table

log = logging.getLogger(__name__)

#: The fps column: frames over the summed per-frame tracker time of the time files, i.e. the speed of one
#: worker (not the throughput of a run with several workers).
FPS_HEADER = "FPS/worker"
#: Output formats of :func:`report` and their file names under ``out``.
FORMATS = {"table": "report.txt", "csv": "report.csv", "json": "report.json", "latex": "report.tex"}


def _f(value: float | None) -> str:
    return "-" if value is None else f"{value:.{DECIMALS}f}"


def _eval_dict(ev: TrackerEval) -> dict:
    return {
        "success_auc": ev.success_auc,
        "precision_20": ev.precision_20,
        "norm_precision_20": ev.norm_precision_20,
        "success_curve": ev.success_curve.tolist(),
        "precision_curve": ev.precision_curve.tolist(),
        "norm_precision_curve": ev.norm_precision_curve.tolist(),
        "frames": ev.frames,
    }


@dataclass
class Report:
    """Scores of several trackers on one benchmark under one rule set.

    Attributes:
        benchmark: benchmark name.
        rule: rule-set name.
        evals: tracker name -> :class:`~nighttrack.benchmarks.evaluation.TrackerEval`, ranked by AUC.
        attribute_names: attributes reported (empty unless ``attributes=True`` and the benchmark has some).
        files: files written by :func:`report`.
        notes: lines printed under the table (ground-truth rows the rule sets disagree on; trackers scored
            on different sequence sets).
        attribute_long_names: attribute code -> full name (``Viewpoint change`` for ``VC``), for titles.
    """

    benchmark: str
    rule: str
    evals: dict[str, TrackerEval]
    attribute_names: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    attribute_long_names: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        ranked = sorted(self.evals.values(), key=lambda e: (-e.success_auc, e.tracker))
        self.evals = {e.tracker: e for e in ranked}

    def attribute_title(self, attribute: str) -> str:
        """``Viewpoint change (VC)``; the code alone when its full name is unknown."""
        full = self.attribute_long_names.get(attribute)
        return f"{full} ({attribute})" if full else attribute

    def view(self, attribute: str = ALL) -> dict[str, TrackerEval]:
        """Tracker -> scores over the whole benchmark (``ALL``) or one attribute, ranked by AUC."""
        if attribute == ALL:
            return self.evals
        views = {name: ev.attribute(attribute) for name, ev in self.evals.items()}
        return dict(sorted(views.items(), key=lambda kv: (-kv[1].success_auc, kv[0])))

    @property
    def has_fps(self) -> bool:
        return any(e.fps is not None for e in self.evals.values())

    def table(self, attribute: str = ALL) -> str:
        """The ranked text table (3 decimals): tracker, success AUC, P@20, norm. P@20, frames[, FPS]."""
        headers = ["Tracker", "Success", "Prec@20", "NormP@20", "Frames"] + (
            [FPS_HEADER] if self.has_fps else []
        )
        rows = []
        for name, ev in self.view(attribute).items():
            row = [name, _f(ev.success_auc), _f(ev.precision_20), _f(ev.norm_precision_20), str(ev.frames)]
            if self.has_fps:
                row.append("-" if ev.fps is None else f"{ev.fps:.1f}")
            rows.append(row)
        n_seq = len(next(iter(self.view(attribute).values())).sequences) if self.evals else 0
        where = (
            self.benchmark if attribute == ALL else f"{self.benchmark} - {self.attribute_title(attribute)}"
        )
        return text_table(headers, rows, title=f"OPE on {where} ({n_seq} seq., rule {self.rule})")

    @property
    def text(self) -> str:
        """The whole-benchmark table, then one table per reported attribute."""
        shown = self.shown_attributes()
        notes = "".join(f"\nnote: {n}" for n in self.notes + self.sequence_notes())
        return self.table() + notes + "".join("\n\n" + self.table(a) for a in shown)

    def shown_attributes(self) -> list[str]:
        """The reported attributes that have at least one sequence (tables skip the others)."""
        return [a for a in self.attribute_names if any(e.attribute(a).sequences for e in self.evals.values())]

    def sequence_notes(self) -> list[str]:
        """A note per tracker scored on fewer sequences than the others (``--skip-bad``)."""
        if not self.evals:
            return []
        most = max(len(e.sequences) for e in self.evals.values())
        return [
            f"{name} is scored on {len(e.sequences)} of {most} sequences (skipped: see warnings)"
            for name, e in self.evals.items()
            if len(e.sequences) < most
        ]

    def __str__(self) -> str:
        return self.text

    def sequence_table(self) -> str:
        """Per-sequence scores (pysot's video-level view, but with P@20): one row per sequence, AUC and
        P@20 for each tracker, 3 decimals; ``-`` where a tracker has no score for that sequence."""
        names = list(self.evals)
        headers = ["Sequence"] + [h for n in names for h in (f"{n} AUC", f"{n} P@20")]
        scores = {n: ev.sequence_scores() for n, ev in self.evals.items()}
        seqs = list(dict.fromkeys(s for ev in self.evals.values() for s in ev.sequences))
        rows = []
        for seq in seqs:
            row = [seq]
            for n in names:
                sc = scores[n].get(seq)
                row += ["-", "-"] if sc is None else [_f(sc["success_auc"]), _f(sc["precision_20"])]
            rows.append(row)
        return text_table(headers, rows, title=f"Per-sequence OPE on {self.benchmark} (rule {self.rule})")

    def to_dict(self) -> dict:
        """The JSON object: tracker name -> scores (key names in the module docstring)."""
        out = {}
        for name, ev in self.evals.items():
            entry = _eval_dict(ev)
            entry.update(fps=ev.fps, rule=self.rule, benchmark=self.benchmark, sequences=ev.sequence_scores())
            if self.attribute_names:
                entry["attributes"] = {}
                for attr in self.attribute_names:
                    sub = ev.attribute(attr)
                    entry["attributes"][attr] = {**_eval_dict(sub), "n_sequences": len(sub.sequences)}
            if ev.warnings:
                entry["warnings"] = list(ev.warnings)
            out[name] = entry
        return out

    def to_csv(self) -> str:
        """One row per tracker and attribute (``ALL`` first), full precision."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["tracker", "attribute", "sequences", "frames", "success_auc", "precision_20",
                    "norm_precision_20", "fps", "rule", "benchmark"])  # fmt: skip
        for attr in [ALL, *self.attribute_names]:
            for name, ev in self.view(attr).items():
                fps = self.evals[name].fps if attr == ALL else None
                w.writerow([name, attr, len(ev.sequences), ev.frames, repr(ev.success_auc),
                            repr(ev.precision_20), repr(ev.norm_precision_20),
                            "" if fps is None else repr(fps), self.rule, self.benchmark])  # fmt: skip
        return buf.getvalue()

    def to_latex(self, attribute: str = ALL) -> str:
        """A booktabs ``tabular`` (3 decimals), the best value of each score column in bold."""
        view = self.view(attribute)
        cols = ("success_auc", "precision_20", "norm_precision_20")
        best = {c: max((round(getattr(e, c), DECIMALS) for e in view.values()), default=None) for c in cols}
        where = f"{self.benchmark} ({attribute}), rule {self.rule}"
        lines = [
            f"% OPE on {latex_escape(where)}",
            r"\begin{tabular}{lccc}",
            r"\toprule",
            r"Tracker & Succ. & Prec. & Norm. Prec. \\",
            r"\midrule",
        ]
        for name, ev in view.items():
            cells = []
            for c in cols:
                v = round(getattr(ev, c), DECIMALS)
                cells.append(rf"\textbf{{{v:.{DECIMALS}f}}}" if v == best[c] else f"{v:.{DECIMALS}f}")
            lines.append(f"{latex_escape(name)} & " + " & ".join(cells) + r" \\")
        lines += [r"\bottomrule", r"\end{tabular}"]
        return "\n".join(lines) + "\n"

    def render(self, fmt: str) -> str:
        """The report as ``table``, ``csv``, ``json`` or ``latex`` text."""
        import json

        if fmt == "table":
            return self.text
        if fmt == "csv":
            return self.to_csv()
        if fmt == "json":
            return json.dumps(self.to_dict(), indent=2)
        if fmt == "latex":
            return "\n".join(self.to_latex(a) for a in [ALL, *self.shown_attributes()])
        raise UnknownNameError("report format", fmt, FORMATS)

    def write(
        self, out: str | os.PathLike, formats: Iterable[str] = ("table", "json"), plots: bool = True
    ) -> list[Path]:
        """Write the chosen formats (atomically) and, with ``plots``, PNG+PDF plots under ``out/plots``."""
        out = Path(out)
        written = []
        for fmt in dict.fromkeys(formats):
            if fmt not in FORMATS:
                raise UnknownNameError("report format", fmt, FORMATS)
            path = out / FORMATS[fmt]
            if fmt == "json":
                written.append(atomic_write_json(path, self.to_dict()))
            else:
                written.append(atomic_write_text(path, self.render(fmt).rstrip("\n") + "\n"))
        if plots and self.evals:
            from .plots import plot_report

            written += plot_report(self, out / "plots")
        self.files += written
        return written


def evaluate_all(
    results_root: str | os.PathLike,
    benchmark: Benchmark,
    trackers: Sequence[str] | None = None,
    rule: str | Rule = "pysot",
    pad: bool = False,
    skip_bad: bool = False,
) -> dict[str, TrackerEval]:
    """:func:`~nighttrack.benchmarks.evaluation.evaluate_tracker` for each tracker (all found if ``None``)."""
    names = list(trackers) if trackers else list_trackers(results_root, benchmark.name)
    return {n: evaluate_tracker(benchmark, results_root, n, rule, pad, skip_bad) for n in names}


def missing_sequences(
    results_root: str | os.PathLike, benchmark: Benchmark, trackers: Sequence[str] | None = None
) -> dict[str, list[str]]:
    """Partial runs: tracker name -> the benchmark's sequences its folder has no results file for, in the
    benchmark's order, for each tracker (all found if ``None``) that lacks some; complete runs are absent.
    A run made with ``eval --sequences`` on part of the benchmark is partial on the whole benchmark."""
    names = list(trackers) if trackers else list_trackers(results_root, benchmark.name)
    out = {}
    for name in names:
        have = set(list_result_sequences(tracker_dir(results_root, benchmark.name, name)))
        missing = [seq.name for seq in benchmark.sequences if seq.name not in have]
        if missing:
            out[name] = missing
    return out


def partial_runs_message(
    missing: Mapping[str, Sequence[str]], benchmark: Benchmark, complete: Sequence[str]
) -> str:
    """One line naming the partial runs of :func:`missing_sequences` and the three ways on: finish them,
    score the complete runs only (``--trackers``), or score each run on the sequences it has
    (``--skip-bad``)."""
    total = len(benchmark.sequences)

    def one(name: str, absent: Sequence[str]) -> str:
        few = ", ".join(absent[:2]) + (f" and {len(absent) - 2} more" if len(absent) > 2 else "")
        return f"{name} ({total - len(absent)} of {total}; no {few})"

    runs = "; ".join(one(n, a) for n, a in missing.items())
    only = f"--trackers {' '.join(complete)} scores the complete runs only; " if complete else ""
    return (
        f"{len(missing)} run(s) on {benchmark.name} have results for only some of its {total} sequences: "
        f"{runs}. Finish them (rerun the same eval: finished sequences are kept), or: {only}--skip-bad "
        "scores each run on the sequences it has (the table notes how many)"
    )


def report(
    results_root: str | os.PathLike,
    benchmark: Benchmark | str | os.PathLike,
    trackers: Sequence[str] | None = None,
    rule: str | Rule = "pysot",
    attributes: bool = False,
    out: str | os.PathLike | None = None,
    formats: Sequence[str] = ("table",),
    pad: bool = False,
    skip_bad: bool = False,
    plots: bool = True,
) -> Report:
    """Score every tracker under ``<results_root>/<benchmark>/`` and optionally write the report files.

    Args:
        results_root: results root in the pysot layout (or the benchmark's results folder itself).
        benchmark: a :class:`Benchmark`, a path or a registered name.
        trackers: tracker folder names; ``None`` = every tracker folder found.
        rule: rule set (see :func:`~nighttrack.rules.list_rules`).
        attributes: add per-attribute tables, JSON entries and plots (benchmarks with attribute flags).
        out: folder for the files; ``None`` writes nothing. With ``out`` the JSON is always written.
        formats: any of ``table``, ``csv``, ``json``, ``latex`` (files ``report.txt/.csv/.json/.tex``).
        pad, skip_bad: the length and bad-input policies of ``evaluate_tracker``.
        plots: with ``out``, write success / precision / normalised precision plots (PNG and PDF).

    Returns:
        The :class:`Report`; ``report.text`` is the ranked table.
    """
    if not isinstance(benchmark, Benchmark):
        benchmark = load_benchmark(benchmark, skip_bad=skip_bad)
    rule = get_rule(rule)
    if attributes and not benchmark.attribute_names:
        log.warning("%s has no attribute flags; per-attribute results skipped", benchmark.name)
    if trackers is not None and not trackers:
        raise InputContractError("report: empty tracker list")
    evals = evaluate_all(results_root, benchmark, trackers, rule, pad, skip_bad)
    rep = Report(benchmark.name, rule.name, evals, list(benchmark.attribute_names) if attributes else [])
    rep.attribute_long_names = attribute_long_names(benchmark.kind)
    rep.notes.append(groundtruth_note(benchmark))
    if out is not None:
        rep.write(out, formats=[*formats, "json"], plots=plots)
    return rep
