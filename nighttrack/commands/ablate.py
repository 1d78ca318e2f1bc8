"""``nighttrack ablate``: the chains of the CGDenoiser paper's Table I, its table, bootstrap intervals.

The rows: the tracker on the benchmark's daylight copies (upper bound; when ``<root>/day/`` exists or
with ``--day``), the raw night tracker (no stages), the enhanced tracker (the baseline), and the
enhanced tracker with CGDenoiser with MKCR only (``cgd-mkcr``), NRTC only (``cgd-nrtc``) and the full
model (``cgd``). Results that already exist are reused (the runner skips complete sequences). The table
gives Prec. (P@20), its gain Δp % over the baseline, Succ. (success AUC) and Δs %, each Δ with its 95 %
paired bootstrap interval over sequences, as text, CSV, JSON (full precision, per-sequence scores) and
LaTeX, plus the success and precision plots (baseline dashed) of ``nighttrack.reports.compare``.
With ``--pool`` the rows also run on further benchmarks (e.g. more held-out splits), each gets its own
table, and one more table pools all their sequences (``nighttrack.benchmarks.pool_evals``).
"""

from __future__ import annotations

import argparse
import csv
import io
import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .chain_options import (
    add_benchmark_argument,
    add_chain_arguments,
    load_benchmark_arg,
    load_pooled,
    parse_options,
    run_spec,
)
from .report import wrote_line
from .run_options import (
    add_bootstrap_arguments,
    add_run_arguments,
    check_bootstrap_arguments,
    check_run_arguments,
    run_on_benchmark,
)

HELP = "run the chains of the paper's ablation (day, raw, baseline, MKCR only, NRTC only, full CGD)"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP

log = logging.getLogger(__name__)

#: Ablation rows in the paper's order: key, label (``{enhancer}`` is filled in).
ROWS = (
    ("day", "tracker on day copies (upper bound)"),
    ("raw", "raw night (no stages)"),
    ("base", "+ {enhancer} (baseline)"),
    ("mkcr", "+ {enhancer} + CGD: MKCR only"),
    ("nrtc", "+ {enhancer} + CGD: NRTC only"),
    ("full", "+ {enhancer} + CGD: MKCR + NRTC (full)"),
)
#: The row every Δ is relative to.
BASELINE = "base"
#: Denoiser of each CGD row.
DENOISERS = {"mkcr": "cgd-mkcr", "nrtc": "cgd-nrtc", "full": "cgd"}
#: Per-sequence scores behind the two Δ columns: column key -> TrackerEval score name.
SCORE_KEYS = {"prec": "precision_20", "succ": "success_auc"}


@dataclass(frozen=True)
class AblationRow:
    """One row of the table.

    Attributes:
        key: ``day``, ``raw``, ``base``, ``mkcr``, ``nrtc`` or ``full``.
        label: the text in the table.
        spec: the chain (:class:`~nighttrack.pipeline.RunSpec`).
        run_name: the results folder name.
        day: run on the benchmark's daylight copy (``<root>/day``) instead of the night frames.
    """

    key: str
    label: str
    spec: Any
    run_name: str
    day: bool = False

    @property
    def ident(self) -> str:
        """Unique name among the rows (the day row shares its run name with the raw row)."""
        return f"{self.run_name}@day" if self.day else self.run_name


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_chain_arguments(parser)
    parser.set_defaults(enhancer="dce")
    add_benchmark_argument(parser)
    parser.add_argument(
        "--variant-weights",
        nargs="+",
        default=None,
        metavar="KEY=W",
        help="weights of the CGD variants: mkcr=W nrtc=W full=W (default: the bundled ablation variants)",
    )
    parser.add_argument(
        "--tag", default=None, help="suffix of the denoised runs' names (use it with --variant-weights)"
    )
    parser.add_argument(
        "--day",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the upper-bound row on <benchmark>/day (default: when that folder exists)",
    )
    parser.add_argument(
        "--rows",
        nargs="+",
        default=None,
        choices=[key for key, _ in ROWS],
        metavar="ROW",
        help="only these rows, e.g. raw base full for raw / + enhancer / + enhancer + CGD (default: all; "
        "the baseline, base, is always run): " + ", ".join(key for key, _ in ROWS),
    )
    add_bootstrap_arguments(
        parser,
        "paired bootstrap resamples over sequences for the Δ intervals",
        "seed of the bootstrap resamples (default 0)",
    )
    parser.add_argument(
        "--pool",
        nargs="+",
        default=None,
        metavar="PATH|NAME",
        help="more benchmarks (e.g. further held-out splits): run the rows on each, write each one's table, "
        "and one pooled over all their sequences (equal weight per sequence, names <benchmark>/<seq>)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="table/plots folder (default <results>/ablation/<benchmark>/<baseline>; with --pool the pooled "
        "table's, default <results>/ablation/pooled-<n>/<baseline>)",
    )
    add_run_arguments(parser)


def ablation_specs(
    base_spec, variant_weights: dict[str, str], tag: str | None = None, day: bool = False
) -> list[AblationRow]:
    """The rows, in the paper's order: ``day`` (with ``day``), ``raw`` (when the base has an enhancer),
    ``base`` and the three CGD variants. ``base_spec`` is the enhanced tracker without denoiser."""
    unknown = sorted(set(variant_weights) - set(DENOISERS))
    if unknown:
        from nighttrack.errors import UnknownNameError

        raise UnknownNameError("ablation variant (--variant-weights)", unknown[0], list(DENOISERS))
    labels = {key: label.format(enhancer=base_spec.enhancer) for key, label in ROWS}
    raw = base_spec.replace(enhancer="none", denoiser="none")
    out = []
    if day:
        out.append(AblationRow("day", labels["day"], raw, raw.run_name, day=True))
    if raw.run_name != base_spec.run_name:
        out.append(AblationRow("raw", labels["raw"], raw, raw.run_name))
    else:
        log.info("no raw-night row: the baseline has no enhancer")
    out.append(AblationRow("base", labels["base"], base_spec, base_spec.run_name))
    for key, denoiser in DENOISERS.items():
        spec = base_spec.replace(denoiser=denoiser, denoiser_weights=variant_weights.get(key))
        out.append(AblationRow(key, labels[key], spec, spec.run_name + (f"_{tag}" if tag else "")))
    return out


def day_benchmark(benchmark, wanted: bool | None):
    """The daylight copy ``<root>/day`` as a benchmark named ``<name>-day`` with the same sequences, or
    ``None`` (with an INFO line) when there is none and ``wanted`` is not ``True``.

    Raises:
        MissingDataError: ``wanted`` is ``True`` and the benchmark has no day copy.
    """
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.errors import MissingDataError

    if wanted is False:
        return None
    folder = Path(benchmark.root) / "day"
    if not folder.is_dir():
        if wanted:
            raise MissingDataError(f"{folder}: no day copy for the --day row (SynthDark benchmarks have one)")
        log.info("no day-copy row: %s has no day/ folder", benchmark.root)
        return None
    day = load_benchmark(folder)
    return replace(day, name=f"{benchmark.name}-day", sequences=[day[s.name] for s in benchmark.sequences])


def _gain(value: float | None) -> str:
    return "-" if value is None else f"{value:+.2f}"


def ablation_rows(
    rows: list[AblationRow], evals: dict, resamples: int = 10_000, seed: int = 0, level: float = 0.95
) -> list[dict]:
    """Table rows from each row's scores (``evals``: :attr:`AblationRow.ident` -> TrackerEval).

    Each dict: ``key``, ``chain`` (label), ``run``, ``benchmark``, ``prec`` (P@20), ``succ`` (AUC),
    ``dp`` / ``ds`` (Δ % over the baseline from the 3-decimal values, the paper's convention; ``None`` for
    the baseline), ``dp_ci`` / ``ds_ci`` (:meth:`PairedBootstrap.to_dict` of the per-sequence paired
    bootstrap over the baseline, full precision; ``None`` for the baseline or with ``resamples=0``) and
    ``sequences`` (per sequence ``precision_20``, ``success_auc``).
    """
    from nighttrack.bootstrap import paired_bootstrap
    from nighttrack.reports.compare import gain_percent

    base_row = next(r for r in rows if r.key == BASELINE)
    base = evals[base_row.ident]
    base_seq = base.sequence_scores()
    out = []
    for r in rows:
        ev = evals[r.ident]
        seq = ev.sequence_scores()
        row = {"key": r.key, "chain": r.label, "run": r.run_name, "benchmark": ev.benchmark}
        for col, score in SCORE_KEYS.items():
            value = getattr(ev, score)
            row[col] = value
            d, ci = f"d{col[0]}", f"d{col[0]}_ci"
            row[d] = None if r.key == BASELINE else gain_percent(getattr(base, score), value)
            row[ci] = None
            if r.key != BASELINE and resamples > 0:
                row[ci] = paired_bootstrap(
                    {n: s[score] for n, s in base_seq.items()}, {n: s[score] for n, s in seq.items()},
                    resamples, seed, level, what=f"{score} of {r.ident} against {base_row.ident}",
                ).to_dict()  # fmt: skip
        row["sequences"] = {n: {k: s[k] for k in SCORE_KEYS.values()} for n, s in seq.items()}
        out.append(row)
    return out


def _interval(ci: dict | None) -> str:
    from nighttrack.bootstrap import record_interval_text

    return record_interval_text(ci)


def _delta_cell(row: dict, col: str) -> str:
    """``+8.77 [+3.1, +14.2]`` (Δ % and its interval), ``+8.77`` without interval, ``-`` for the baseline."""
    text, interval = _gain(row[f"d{col[0]}"]), _interval(row.get(f"d{col[0]}_ci"))
    return f"{text} {interval}" if interval else text


def format_table(rows: list[dict], title: str) -> str:
    """Text table in the paper's layout: 3 decimals, gains in percent (2 decimals), intervals (1)."""
    ci = any(r.get("dp_ci") for r in rows)
    dhead = [f"Δ{c} %" + (" [95% CI]" if ci else "") for c in ("p", "s")]
    cells = [
        (r["chain"], f"{r['prec']:.3f}", _delta_cell(r, "prec"), f"{r['succ']:.3f}", _delta_cell(r, "succ"))
        for r in rows
    ]
    heads = ("Chain", "Prec.", dhead[0], "Succ.", dhead[1])
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    head = f"{heads[0]:<{widths[0]}}" + "".join(f"  {h:>{w}}" for h, w in zip(heads[1:], widths[1:]))
    lines = [title, head, "-" * len(head)]
    for c in cells:
        lines.append(f"{c[0]:<{widths[0]}}" + "".join(f"  {v:>{w}}" for v, w in zip(c[1:], widths[1:])))
    return "\n".join(lines)


def format_csv(rows: list[dict]) -> str:
    """CSV: scores 3 decimals, gains and interval bounds 2 decimals (empty when undefined)."""

    def num(value: float | None, decimals: int) -> str:
        return "" if value is None else f"{value:.{decimals}f}"

    def bound(ci: dict | None, key: str) -> str:
        return num(ci.get(key) if ci else None, 2)

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["chain", "run", "prec", "delta_p_percent", "delta_p_low", "delta_p_high",
                     "succ", "delta_s_percent", "delta_s_low", "delta_s_high", "benchmark"])  # fmt: skip
    for r in rows:
        writer.writerow(
            [r["chain"], r["run"], num(r["prec"], 3), num(r["dp"], 2), bound(r.get("dp_ci"), "low"),
             bound(r.get("dp_ci"), "high"), num(r["succ"], 3), num(r["ds"], 2), bound(r.get("ds_ci"), "low"),
             bound(r.get("ds_ci"), "high"), r["benchmark"]]
        )  # fmt: skip
    return buf.getvalue()


def format_latex(rows: list[dict], caption: str) -> str:
    """A ``table`` environment: Chain, Prec., Δp (%), Succ., Δs (%); intervals in small type."""

    from nighttrack.tables import latex_escape as esc

    def delta(row: dict, col: str) -> str:
        interval = _interval(row.get(f"d{col[0]}_ci"))
        return _gain(row[f"d{col[0]}"]) + (rf" {{\scriptsize {interval}}}" if interval else "")

    ci = any(r.get("dp_ci") for r in rows)
    note = r" [95\% CI]" if ci else ""
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{esc(caption)}}}",
        r"\begin{tabular}{lcccc}",
        r"\hline",
        rf"Chain & Prec. & $\Delta_p$ (\%){note} & Succ. & $\Delta_s$ (\%){note} \\",
        r"\hline",
    ]
    for r in rows:
        cells = [esc(r["chain"]), f"{r['prec']:.3f}", delta(r, "prec"), f"{r['succ']:.3f}", delta(r, "succ")]
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\hline", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def _write_tables(
    rows: list[AblationRow], evals: dict, args: argparse.Namespace, out: Path, record: dict[str, Any]
) -> list[Path]:
    """Compare, tabulate and write one ablation (one benchmark, or several pooled); print the table."""
    from nighttrack.io import atomic_write_json, atomic_write_text
    from nighttrack.reports import compare

    base_row = next(r for r in rows if r.key == BASELINE)
    labels = {r.ident: r.label for r in rows}
    stages = [r.ident for r in rows if r.key != BASELINE]
    comp = compare(evals, base_row.ident, stages, labels=labels, out=out, plots=not args.no_plots)
    table_rows = ablation_rows(rows, evals, args.bootstrap, args.bootstrap_seed)
    title = (
        f"Ablation on {record['benchmark']} ({record['sequences']} seq., rule {args.rule}), "
        f"baseline {base_row.run_name}"
        + (f"; 95% paired bootstrap CI over sequences, {args.bootstrap} resamples" if args.bootstrap else "")
    )
    text = format_table(table_rows, title)
    record = {
        **record,
        "rule": args.rule,
        "baseline": base_row.run_name,
        "bootstrap": {"resamples": args.bootstrap, "seed": args.bootstrap_seed, "level": 0.95},
        "delta": "percent over the baseline; 'dp'/'ds' from 3-decimal values (the paper's), "
        "'*_ci' from full-precision per-sequence scores",
        "rows": table_rows,
    }
    files = [
        atomic_write_text(out / "ablation.txt", text + "\n"),
        atomic_write_text(out / "ablation.csv", format_csv(table_rows)),
        atomic_write_json(out / "ablation.json", record),
        atomic_write_text(out / "ablation.tex", format_latex(table_rows, title)),
    ]
    print()
    print(text)
    return files + list(comp.files)


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.benchmarks import evaluate_tracker, pool_evals
    from nighttrack.errors import InputContractError

    check_run_arguments(args)
    check_bootstrap_arguments(args)
    if args.pool and args.sequences:
        raise InputContractError(
            "--sequences and --pool: choose sequences of one benchmark, or pool whole benchmarks"
        )
    torch.set_num_threads(max(1, args.threads))
    base = run_spec(args, denoiser="none")
    benchmarks = load_pooled(load_benchmark_arg(args), args.pool or [], args.skip_bad)
    from nighttrack.paths import check_not_input

    for b in benchmarks:
        check_not_input(b.root, args.results, "--results")  # results never land inside a dataset
    names = [b.name for b in benchmarks]
    if args.sequences:
        from .run_options import select_sequences

        benchmarks[0] = replace(benchmarks[0], sequences=select_sequences(benchmarks[0], args.sequences))
    days = [day_benchmark(b, args.day) for b in benchmarks]
    with_day = all(d is not None for d in days)
    if not with_day and any(d is not None for d in days):
        log.info("no day-copy row: not every pooled benchmark has a day/ folder")
    weights = parse_options(args.variant_weights, "--variant-weights")
    weights = {k: str(v) for k, v in weights.items()}
    first = base.build_tracker()
    base = base.resolved()
    if args.rows and "day" not in args.rows:
        with_day = False
    rows = ablation_specs(base, weights, args.tag, day=with_day)
    if args.rows:
        rows = [r for r in rows if r.key in args.rows or r.key == BASELINE]
    failed = 0
    for benchmark, day in zip(benchmarks, days):
        for row in rows:
            tracker = first if row.key == BASELINE else row.spec.build_tracker()
            summary = run_on_benchmark(row.spec, day if row.day else benchmark, args, row.run_name, tracker)
            print(summary.text())
            failed += len(summary.failed)
    if failed:
        print(f"{failed} sequences failed; fix them and rerun (finished sequences are kept)")
        return 1
    base_row = next(r for r in rows if r.key == BASELINE)
    skip = bool(args.skip_bad or args.sequences)
    per_benchmark: list[dict] = []
    written: list[tuple[Path, list[Path]]] = []
    for benchmark, day in zip(benchmarks, days):
        evals = {}
        for row in rows:
            ev = evaluate_tracker(
                day if row.day else benchmark, args.results, row.run_name, args.rule, False, skip
            )
            evals[row.ident] = replace(ev, tracker=row.ident)
        per_benchmark.append(evals)
        default_out = args.results / "ablation" / benchmark.name / base_row.run_name
        out = default_out if args.pool or args.out is None else args.out
        record = {
            "benchmark": benchmark.name,
            "day_benchmark": day.name if with_day else None,
            "sequences": len(benchmark),
        }
        written.append((out, _write_tables(rows, evals, args, out, record)))
    if args.pool:
        name = "+".join(names)
        pooled = {r.ident: pool_evals([ev[r.ident] for ev in per_benchmark], name, names) for r in rows}
        out = args.out or args.results / "ablation" / f"pooled-{len(benchmarks)}" / base_row.run_name
        record = {
            "benchmark": name,
            "pooled": [{"benchmark": b.name, "sequences": len(b)} for b in benchmarks],
            "day_benchmark": "+".join(d.name for d in days) if with_day else None,
            "sequences": sum(len(b) for b in benchmarks),
        }
        written.append((out, _write_tables(rows, pooled, args, out, record)))
    for folder, paths in written:
        print(wrote_line(folder, paths))  # one line per folder, as eval and report print
    return 0
