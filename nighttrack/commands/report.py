"""``nighttrack report``: OPE tables, JSON, CSV, LaTeX and plots over a folder of pysot-format results."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "score a results folder (pysot layout) on a benchmark: table, JSON, CSV, LaTeX, plots"
DESCRIPTION = (
    "Score every tracker folder under RESULTS/<benchmark>/ against the benchmark's ground truth with one "
    "OPE rule set, print the ranked table (3 decimals) and write report.json, the chosen formats and "
    "the success / precision / normalised precision plots (PNG and PDF) to --out, and (with the plots, or "
    "--html) one self-contained report.html. With --base and --stage, also print and write the "
    "with/without-stage comparison with relative gains and their 95% paired bootstrap intervals over "
    "sequences; with --pool, that comparison once more over the sequences of several benchmarks together."
)

#: Report formats (see nighttrack.reports.report.FORMATS).
FORMAT_CHOICES = ("table", "csv", "json", "latex")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .names import DEFAULT_RULE, rule_names

    parser.add_argument("--results", required=True, type=Path, help="results root (pysot layout)")
    parser.add_argument(
        "--benchmark", required=True, help="benchmark folder, pysot .json index, or registered name"
    )
    parser.add_argument("--trackers", nargs="+", default=None, metavar="NAME", help="default: all found")
    parser.add_argument(
        "--rule",
        default=DEFAULT_RULE,
        choices=rule_names(),
        help=f"OPE rule set of nighttrack/rules.json (default {DEFAULT_RULE}, the STVIR rule)",
    )
    parser.add_argument("--attributes", action="store_true", help="per-attribute tables, JSON and plots")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default RESULTS/_reports/<benchmark>/<rule>); report.json is always written",
    )
    parser.add_argument(
        "--format",
        dest="formats",
        nargs="+",
        default=["table"],
        choices=FORMAT_CHOICES,
        help="what to print and write (default table)",
    )
    parser.add_argument("--no-plots", action="store_true", help="do not write plots")
    parser.add_argument("--per-sequence", action="store_true", help="also print per-sequence AUC and P@20")
    parser.add_argument(
        "--pad", action="store_true", help="pad results shorter than the ground truth with NaN"
    )
    parser.add_argument(
        "--skip-bad", action="store_true", help="warn and skip bad sequences instead of failing"
    )
    parser.add_argument("--base", default=None, help="comparison: the tracker without the stage")
    parser.add_argument("--stage", nargs="+", default=None, metavar="NAME", help="comparison: with the stage")
    parser.add_argument(
        "--bootstrap",
        type=int,
        default=10_000,
        metavar="N",
        help="comparison: paired bootstrap resamples over sequences for the gains' intervals (0 = none)",
    )
    parser.add_argument("--bootstrap-seed", type=int, default=0, help="seed of the bootstrap resamples")
    parser.add_argument(
        "--pool",
        nargs="+",
        default=None,
        metavar="PATH|NAME",
        help="comparison: more benchmarks whose results are under RESULTS too; the comparison is also "
        "written pooled over all their sequences (<out>/pooled, or RESULTS/_reports/pooled-<n>/<rule>)",
    )
    parser.add_argument(
        "--html",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="write the self-contained report.html (default: with the plots, i.e. unless --no-plots)",
    )
    parser.add_argument(
        "--no-thumbnails",
        action="store_true",
        help="HTML without the per-sequence crop strips (recomputed on each sequence's first frame)",
    )


def run(args: argparse.Namespace) -> int:
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.errors import InputContractError
    from nighttrack.reports import compare, report

    if (args.base is None) != (args.stage is None):
        raise InputContractError("report: --base and --stage go together")
    if args.pool and args.base is None:
        raise InputContractError("report: --pool pools the comparison; give --base and --stage with it")
    if args.bootstrap < 0:
        raise InputContractError(f"--bootstrap: expected resamples >= 0, got {args.bootstrap}")
    benchmark = load_benchmark(args.benchmark, skip_bad=args.skip_bad)
    out = args.out or args.results / "_reports" / benchmark.name / args.rule
    rep = report(
        args.results,
        benchmark,
        trackers=args.trackers,
        rule=args.rule,
        attributes=args.attributes,
        out=out,
        formats=args.formats,
        pad=args.pad,
        skip_bad=args.skip_bad,
        plots=not args.no_plots,
    )
    for fmt in args.formats:
        print(rep.render(fmt).rstrip("\n"))
    if args.per_sequence:
        print()
        print(rep.sequence_table())
    comparisons = []
    if args.base is not None:
        comp = compare(
            rep, args.base, args.stage, out=out, plots=not args.no_plots,
            resamples=args.bootstrap, seed=args.bootstrap_seed,
        )  # fmt: skip
        comparisons.append(comp)
        print()
        print(comp.table())
    if args.pool:
        pooled = pooled_comparison(args, benchmark)
        print()
        print(pooled.table())
        print(f"wrote the pooled comparison to {pooled.files[0].parent}")
    if args.html if args.html is not None else not args.no_plots:
        write_html_report(rep, benchmark, args, out, comparisons)
    print(f"\nwrote {len(rep.files)} files to {out}")
    return 0


def pooled_comparison(args: argparse.Namespace, benchmark):
    """``--base`` against ``--stage`` over the sequences of ``--benchmark`` and every ``--pool`` benchmark
    together (``nighttrack.benchmarks.pool_evals``: equal weight per sequence), written to
    ``<out>/pooled`` or ``RESULTS/_reports/pooled-<n>/<rule>``."""
    from nighttrack.benchmarks import evaluate_tracker, pool_evals
    from nighttrack.reports import compare

    from .chain_options import load_pooled

    benchmarks = load_pooled(benchmark, args.pool, args.skip_bad)
    evals = {}
    for tracker in [args.base, *args.stage]:
        scored = [
            evaluate_tracker(b, args.results, tracker, args.rule, args.pad, args.skip_bad) for b in benchmarks
        ]
        evals[tracker] = pool_evals(scored)
    if args.out:
        out = args.out / "pooled"
    else:
        out = args.results / "_reports" / f"pooled-{len(benchmarks)}" / args.rule
    return compare(
        evals, args.base, args.stage, out=out, plots=not args.no_plots,
        resamples=args.bootstrap, seed=args.bootstrap_seed,
    )  # fmt: skip


def write_html_report(rep, benchmark, args: argparse.Namespace, out: Path, comparisons: list) -> Path:
    """``<out>/report.html``: the given comparisons, else those found from the run names; thumbnails
    unless ``--no-thumbnails``; plots unless ``--no-plots``. Prints its path."""
    from nighttrack.reports.html import auto_comparisons, recompute_thumbnails, write_html

    comparisons = comparisons or auto_comparisons(rep)
    thumbs = None if args.no_thumbnails else recompute_thumbnails(args.results, benchmark, rep.evals)
    path = write_html(rep, out, benchmark, comparisons, thumbs, plots=not args.no_plots)
    print(f"html report: {path}")
    return path
