"""``nighttrack ablate``: the four chains of the CGDenoiser paper's Table I and its table.

The rows: the enhanced tracker without denoiser (the base), CGDenoiser with MKCR only (``cgd-mkcr``),
with NRTC only (``cgd-nrtc``) and the full model (``cgd``). Results that already exist are reused (the
runner skips complete sequences). The table gives Prec. (P@20), its gain Δp % over the base, Succ.
(success AUC) and Δs %, as text, CSV and LaTeX, plus the four-curve success and precision plots
(base dashed) of ``nighttrack.benchmarks.compare``.
"""

from __future__ import annotations

import argparse
import csv
import io
import logging
from pathlib import Path

from .chain_options import (
    add_benchmark_argument,
    add_chain_arguments,
    chain_spec,
    load_benchmark_arg,
    parse_options,
)
from .eval import add_run_arguments, run_chain

HELP = "run the four chains of the paper's ablation (no denoiser, MKCR only, NRTC only, full CGD)"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP

log = logging.getLogger(__name__)

#: Ablation rows: key, denoiser name, label in the table.
ROWS = (
    ("base", "none", "no denoiser"),
    ("mkcr", "cgd-mkcr", "CGD: MKCR only"),
    ("nrtc", "cgd-nrtc", "CGD: NRTC only"),
    ("full", "cgd", "CGD: MKCR + NRTC (full)"),
)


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
        "--out", type=Path, default=None, help="table/plots folder (default <results>/ablation/...)"
    )
    add_run_arguments(parser)


def ablation_specs(base_spec, variant_weights: dict[str, str], tag: str | None = None) -> list[tuple]:
    """``(key, label, spec, run_name)`` for the four rows, in the paper's order."""
    unknown = sorted(set(variant_weights) - {"mkcr", "nrtc", "full"})
    if unknown:
        from nighttrack.errors import UnknownNameError

        raise UnknownNameError("ablation variant (--variant-weights)", unknown[0], ["mkcr", "nrtc", "full"])
    out = []
    for key, denoiser, label in ROWS:
        weights = variant_weights.get(key)
        spec = base_spec.replace(denoiser=denoiser, denoiser_weights=None if key == "base" else weights)
        name = spec.run_name + (f"_{tag}" if tag and key != "base" else "")
        out.append((key, label, spec, name))
    return out


def _gain(value: float | None) -> str:
    return "-" if value is None else f"{value:+.2f}"


def ablation_rows(comp) -> list[dict]:
    """Rows of the table: label, run, Prec., Δp %, Succ., Δs % (from a Comparison)."""
    return [
        {
            "chain": row["label"],
            "run": row["tracker"],
            "prec": row["precision_20"],
            "dp": row["d_precision_20"],
            "succ": row["success_auc"],
            "ds": row["d_success_auc"],
        }
        for row in comp.rows()
    ]


def format_table(rows: list[dict], title: str) -> str:
    """Text table in the paper's layout, 3 decimals, gains in percent with 2 decimals."""
    width = max(len("Chain"), *(len(r["chain"]) for r in rows))
    head = f"{'Chain':<{width}}  {'Prec.':>6}  {'Δp %':>7}  {'Succ.':>6}  {'Δs %':>7}"
    lines = [title, head, "-" * len(head)]
    for r in rows:
        dp, ds = _gain(r["dp"]), _gain(r["ds"])
        lines.append(f"{r['chain']:<{width}}  {r['prec']:>6.3f}  {dp:>7}  {r['succ']:>6.3f}  {ds:>7}")
    return "\n".join(lines)


def format_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["chain", "run", "prec", "delta_p_percent", "succ", "delta_s_percent"])
    for r in rows:
        writer.writerow(
            [r["chain"], r["run"], f"{r['prec']:.3f}", "" if r["dp"] is None else f"{r['dp']:.2f}",
             f"{r['succ']:.3f}", "" if r["ds"] is None else f"{r['ds']:.2f}"]
        )  # fmt: skip
    return buf.getvalue()


def format_latex(rows: list[dict], caption: str) -> str:
    def esc(text: str) -> str:
        for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#")):
            text = text.replace(a, b)
        return text

    lines = [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{esc(caption)}}}",
        r"\begin{tabular}{lcccc}",
        r"\hline",
        r"Chain & Prec. & $\Delta_p$ (\%) & Succ. & $\Delta_s$ (\%) \\",
        r"\hline",
    ]
    for r in rows:
        dp, ds = _gain(r["dp"]), _gain(r["ds"])
        lines.append(f"{esc(r['chain'])} & {r['prec']:.3f} & {dp} & {r['succ']:.3f} & {ds} \\\\")
    lines += [r"\hline", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.benchmarks import compare
    from nighttrack.io import atomic_write_text

    torch.set_num_threads(max(1, args.threads))
    base = chain_spec(args, denoiser="none")
    benchmark = load_benchmark_arg(args)
    if args.sequences:
        from dataclasses import replace

        from .eval import select_sequences

        benchmark = replace(benchmark, sequences=select_sequences(benchmark, args.sequences))
    weights = parse_options(args.variant_weights, "--variant-weights")
    weights = {k: str(v) for k, v in weights.items()}
    first = base.build_tracker()
    base = base.resolved(first)
    rows = ablation_specs(base, weights, args.tag)
    failed = 0
    for key, _label, spec, name in rows:
        tracker = first if key == "base" else spec.build_tracker()
        summary = run_chain(spec, benchmark, args, name, tracker)
        print(summary.text())
        failed += len(summary.failed)
    if failed:
        print(f"{failed} sequences failed; fix them and rerun (finished sequences are kept)")
        return 1
    out = args.out or args.results / "ablation" / benchmark.name / rows[0][3]
    labels = {name: label for _, label, _, name in rows}
    stages = [r[3] for r in rows[1:]]
    comp = compare(
        args.results, rows[0][3], stages, benchmark=benchmark, rule=args.rule, labels=labels, out=out,
        plots=not args.no_plots, skip_bad=bool(args.skip_bad or args.sequences),
    )  # fmt: skip
    table_rows = ablation_rows(comp)
    title = f"Ablation on {benchmark.name} ({len(benchmark)} seq., rule {args.rule}), base {rows[0][3]}"
    text = format_table(table_rows, title)
    files = [
        atomic_write_text(out / "ablation.txt", text + "\n"),
        atomic_write_text(out / "ablation.csv", format_csv(table_rows)),
        atomic_write_text(out / "ablation.tex", format_latex(table_rows, title)),
    ]
    print()
    print(text)
    for path in files + list(comp.files):
        print(f"wrote {path}")
    return 0
