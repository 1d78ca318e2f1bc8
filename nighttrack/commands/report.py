"""``nighttrack report``: OPE tables, JSON, CSV, LaTeX and plots over a folder of pysot-format results."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

HELP = "score a results folder (pysot layout) on a benchmark: table, JSON, CSV, LaTeX, plots"
DESCRIPTION = (
    "Score every tracker folder under RESULTS/<benchmark>/ against the benchmark's ground truth with one "
    "OPE rule set, print the ranked table (3 decimals) and write report.json, the chosen formats and "
    "the success / precision / normalised precision plots (PNG and PDF) to --out (default "
    "RESULTS/reports/<benchmark>/<rule>, where eval writes its report too), and (with the plots, or "
    "--html) one self-contained report.html. With --base and --stage, also print and write the "
    "with/without-stage comparison with relative gains and their 95% paired bootstrap intervals over "
    "sequences; with --pool, that comparison once more over the sequences of several benchmarks together. "
    "With --format json alone, stdout is that one JSON document; everything else goes to stderr."
)

#: The reports folder under a results root (``RESULTS/reports/<benchmark>/<rule>``), for every command.
REPORTS_FOLDER = "reports"

#: Report formats (see nighttrack.reports.report.FORMATS).
FORMAT_CHOICES = ("table", "csv", "json", "latex")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .names import add_rule_argument
    from .run_options import add_bootstrap_arguments

    parser.add_argument("--results", required=True, type=Path, help="results root (pysot layout)")
    parser.add_argument(
        "--benchmark", required=True, help="benchmark folder, pysot .json index, or registered name"
    )
    parser.add_argument("--trackers", nargs="+", default=None, metavar="NAME", help="default: all found")
    add_rule_argument(parser, "OPE rule set of nighttrack/rules.json (pysot: the STVIR rule)")
    parser.add_argument("--attributes", action="store_true", help="per-attribute tables, JSON and plots")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default RESULTS/reports/<benchmark>/<rule>); report.json is always written",
    )
    parser.add_argument(
        "--format",
        dest="formats",
        nargs="+",
        default=["table"],
        choices=FORMAT_CHOICES,
        help="what to print and write (default table); json alone: stdout holds only the JSON",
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
    add_bootstrap_arguments(
        parser,
        "comparison: paired bootstrap resamples over sequences for the gains' intervals",
        "seed of the bootstrap resamples (default 0)",
    )
    parser.add_argument(
        "--pool",
        nargs="+",
        default=None,
        metavar="PATH|NAME",
        help="comparison: more benchmarks whose results are under RESULTS too; the comparison is also "
        "written pooled over all their sequences (<out>/pooled, or RESULTS/reports/pooled-<n>/<rule>)",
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


def reports_dir(results: Path, benchmark_name: str, rule: str) -> Path:
    """``RESULTS/reports/<benchmark>/<rule>``: where ``report`` and ``eval`` write a benchmark's report."""
    return Path(results) / REPORTS_FOLDER / benchmark_name / rule


def wrote_line(folder: Path, files: Iterable[Path]) -> str:
    """One line for a report folder: ``wrote 14 files to DIR: report.html, report.json, plots/``, and
    ``; open DIR/report.html`` when the HTML report is among them."""
    folder = Path(folder)
    files = list(dict.fromkeys(Path(f) for f in files))
    names = []
    for f in files:
        try:
            parts = f.relative_to(folder).parts
        except ValueError:
            parts = (str(f),)
        names.append(parts[0] + ("/" if len(parts) > 1 else ""))
    shown = sorted(dict.fromkeys(names), key=lambda n: (n.endswith("/"), n))
    page = next((f for f in files if f.suffix == ".html"), None)
    return f"wrote {len(files)} files to {folder}: {', '.join(shown)}" + (f"; open {page}" if page else "")


def check_complete(results: Path, benchmark, trackers: list[str] | None) -> None:
    """Refuse partial runs (results for some of the benchmark's sequences only) with one line that names
    them and says how to include or skip them.

    Raises:
        InputContractError: at least one partial run.
    """
    from nighttrack.errors import InputContractError
    from nighttrack.reports.report import missing_sequences, partial_runs_message
    from nighttrack.results import list_trackers

    names = trackers or list_trackers(results, benchmark.name)
    missing = missing_sequences(results, benchmark, names)
    if missing:
        complete = [n for n in names if n not in missing]
        raise InputContractError(f"report: {partial_runs_message(missing, benchmark, complete)}")


def run(args: argparse.Namespace) -> int:
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.errors import InputContractError
    from nighttrack.reports import compare, report

    from .run_options import check_bootstrap_arguments

    if (args.base is None) != (args.stage is None):
        raise InputContractError("report: --base and --stage go together")
    if args.pool and args.base is None:
        raise InputContractError("report: --pool pools the comparison; give --base and --stage with it")
    check_bootstrap_arguments(args)
    benchmark = load_benchmark(args.benchmark, skip_bad=args.skip_bad)
    out = args.out or reports_dir(args.results, benchmark.name, args.rule)
    if not args.skip_bad:
        check_complete(args.results, benchmark, args.trackers)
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
    # with --format json (alone) stdout is the JSON document: every other line goes to stderr
    json_only = list(dict.fromkeys(args.formats)) == ["json"]
    info = sys.stderr if json_only else sys.stdout
    for fmt in dict.fromkeys(args.formats):
        print(rep.render(fmt).rstrip("\n"))
    if args.per_sequence:
        print(file=info)
        print(rep.sequence_table(), file=info)
    comparisons = []
    if args.base is not None:
        comp = compare(
            rep, args.base, args.stage, out=out, plots=not args.no_plots,
            resamples=args.bootstrap, seed=args.bootstrap_seed,
        )  # fmt: skip
        comparisons.append(comp)
        print(file=info)
        print(comp.table(), file=info)
    if args.pool:
        pooled = pooled_comparison(args, benchmark)
        print(file=info)
        print(pooled.table(), file=info)
        print(wrote_line(pooled.files[0].parent, pooled.files), file=info)
    if args.html if args.html is not None else not args.no_plots:
        write_html_report(rep, benchmark, args, out, comparisons)
    files = rep.files + [f for comp in comparisons for f in comp.files]
    print(f"\n{wrote_line(out, files)}", file=info)
    return 0


def pooled_comparison(args: argparse.Namespace, benchmark):
    """``--base`` against ``--stage`` over the sequences of ``--benchmark`` and every ``--pool`` benchmark
    together (``nighttrack.benchmarks.pool_evals``: equal weight per sequence), written to
    ``<out>/pooled`` or ``RESULTS/reports/pooled-<n>/<rule>``."""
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
        out = Path(args.results) / REPORTS_FOLDER / f"pooled-{len(benchmarks)}" / args.rule
    return compare(
        evals, args.base, args.stage, out=out, plots=not args.no_plots,
        resamples=args.bootstrap, seed=args.bootstrap_seed,
    )  # fmt: skip


def write_html_report(rep, benchmark, args: argparse.Namespace, out: Path, comparisons: list) -> Path:
    """``<out>/report.html``: the given comparisons, else those found from the run names; thumbnails
    unless ``--no-thumbnails``; plots unless ``--no-plots``."""
    from nighttrack.reports.html import auto_comparisons, recompute_thumbnails, write_html

    resamples, seed = getattr(args, "bootstrap", 0), getattr(args, "bootstrap_seed", 0)
    comparisons = comparisons or auto_comparisons(rep, resamples, seed)
    skip_thumbs = getattr(args, "no_thumbnails", False)  # eval has no such option: always with them
    thumbs = None if skip_thumbs else recompute_thumbnails(args.results, benchmark, rep.evals)
    return write_html(rep, out, benchmark, comparisons, thumbs, plots=not args.no_plots)
