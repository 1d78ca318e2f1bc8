"""``nighttrack eval``: run a chain over a benchmark (OPE), write pysot results, print the report."""

from __future__ import annotations

import argparse
import logging
from dataclasses import replace
from pathlib import Path

from nighttrack.errors import NightTrackError

from .chain_options import add_benchmark_argument, add_chain_arguments, load_benchmark_arg, run_spec
from .run_options import add_run_arguments, check_run_arguments, run_on_benchmark, select_sequences

HELP = "run a chain (enhancer -> denoiser -> tracker) over a benchmark and report OPE scores"
DESCRIPTION = (
    "Run the chain over every sequence of a benchmark (default: SynthDark mini, generated on first use), "
    "write pysot results files (resumable: complete sequences are skipped), then print the OPE report "
    "and, when the same tracker's results without the denoiser (or the enhancer) exist, the comparison."
)

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_chain_arguments(parser)
    add_benchmark_argument(parser)
    parser.add_argument(
        "--name", default=None, help="run name (default: from the chain, e.g. siamrpnpp-alex+dce)"
    )
    parser.add_argument(
        "--baselines",
        action="store_true",
        help="also run the tracker without the denoiser / enhancer / both (reused) for the comparison",
    )
    add_run_arguments(parser)


def baseline_specs(spec) -> list[tuple[str, object]]:
    """The same tracker without the denoiser, without the enhancer and without both: ``(label, spec)``,
    each run name once, in that order (only those that differ from ``spec``)."""
    out = []
    if spec.denoiser != "none":
        out.append(("without denoiser", spec.replace(denoiser="none")))
    if spec.enhancer != "none":
        out.append(("without enhancer", spec.replace(enhancer="none")))
    if spec.has_stages:
        out.append(("without stages", spec.replace(enhancer="none", denoiser="none")))
    seen, unique = set(), []
    for label, other in out:
        if other.run_name not in seen:
            seen.add(other.run_name)
            unique.append((label, other))
    return unique


def companions(spec, results_root: Path, benchmark_name: str) -> list[tuple[str, str]]:
    """Runs of :func:`baseline_specs` that have a results folder: ``(label, run_name)`` pairs, e.g.
    ``("without denoiser", "siamrpnpp-alex+dce")``."""
    return [
        (label, other.run_name)
        for label, other in baseline_specs(spec)
        if (results_root / benchmark_name / other.run_name).is_dir()
    ]


def report_runs(results_root: Path, benchmark, run_name: str) -> list[str]:
    """The runs the report shows: ``run_name`` first, then every other run of the benchmark that has
    results for all its sequences (a partial one is left out with a warning, which names it)."""
    from nighttrack.reports.report import missing_sequences
    from nighttrack.results import list_trackers

    others = [n for n in list_trackers(results_root, benchmark.name) if n != run_name]
    partial = missing_sequences(results_root, benchmark, others) if others else {}
    if partial:
        log.warning(
            "not in the report (results for only some of the %d sequences; nighttrack report --skip-bad "
            "scores them): %s", len(benchmark.sequences), ", ".join(partial),
        )  # fmt: skip
    return [run_name] + [n for n in others if n not in partial]


def print_report(spec, benchmark, args: argparse.Namespace, run_name: str) -> None:
    """The OPE report of this run and every complete run of the benchmark (table, JSON, plots and
    report.html in ``RESULTS/reports/<benchmark>/<rule>``), the with/without comparisons that apply with
    the 95 % paired bootstrap interval of each gain (a sub-folder each), then one line per folder."""
    from nighttrack.bootstrap import DEFAULT_RESAMPLES
    from nighttrack.reports import compare, report

    from .report import reports_dir, write_html_report, wrote_line

    out = reports_dir(args.results, benchmark.name, args.rule)
    plots = not args.no_plots
    # a --sequences subset: the results folders hold other sequences too; skip them with a warning
    skip = bool(args.skip_bad or args.sequences)
    runs = report_runs(args.results, benchmark, run_name)
    try:
        rep = report(args.results, benchmark, trackers=runs, rule=args.rule, out=out, plots=plots,
                     skip_bad=skip)  # fmt: skip
    except NightTrackError as exc:  # another run is unreadable: report this one and say so
        if runs == [run_name]:
            raise
        log.warning("the report of every run failed (%s); reporting %s alone", exc, run_name)
        rep = report(args.results, benchmark, trackers=[run_name], rule=args.rule, out=out, plots=plots,
                     skip_bad=skip)  # fmt: skip
    print(rep.table())
    for note in rep.sequence_notes():
        print(f"note: {note}")
    comparisons = []

    def comparison(base: str, stages: list[str], folder: str, **kw):
        evals = rep if all(n in rep.evals for n in [base, *stages]) else args.results
        return compare(evals, base, stages, benchmark=benchmark, rule=args.rule, out=out / folder,
                       plots=plots, skip_bad=skip, resamples=DEFAULT_RESAMPLES, **kw)  # fmt: skip

    for label, other in companions(spec, args.results, benchmark.name):
        try:
            comp = comparison(other, [run_name], f"{run_name}_vs_{other}")
        except NightTrackError as exc:  # the other run is incomplete or stale: say so, keep this report
            log.warning("no comparison with %s: %s", other, exc)
            continue
        comparisons.append(comp)
        print(f"\n{label}:")
        print(comp.table())
    chain = chain_steps(spec, args.results, benchmark.name)
    html_order = list(comparisons)
    if chain:
        names = [name for _label, name in chain] + [run_name]
        labels = {name: label for label, name in chain} | {run_name: "+ enhancer + denoiser"}
        try:
            comp = comparison(names[0], names[1:], f"{run_name}_chain", labels=labels)
        except NightTrackError as exc:
            log.warning("no chain comparison: %s", exc)
        else:
            comparisons.append(comp)
            html_order.insert(0, comp)  # the chain step by step first in the HTML report
            print("\nthe chain step by step (gains over the tracker alone):")
            print(comp.table())
    if plots:  # the HTML report, as `nighttrack report` writes it: plots, comparisons, crop strips
        write_html_report(rep, benchmark, args, out, html_order)
    print()
    print(wrote_line(out, rep.files))
    for comp in comparisons:
        print(wrote_line(comp.files[0].parent, comp.files))


def chain_steps(spec, results_root: Path, benchmark_name: str) -> list[tuple[str, str]]:
    """For a run with an enhancer and a denoiser: the tracker alone and + enhancer, when both have results
    (``(label, run_name)``, in that order); otherwise empty. They make one table and one plot of the three.
    """
    if spec.enhancer == "none" or spec.denoiser == "none":
        return []
    steps = [
        ("tracker alone", spec.replace(enhancer="none", denoiser="none").run_name),
        ("+ enhancer", spec.replace(denoiser="none").run_name),
    ]
    if all((results_root / benchmark_name / name).is_dir() for _label, name in steps):
        return steps
    return []


def run(args: argparse.Namespace) -> int:
    import torch

    check_run_arguments(args)  # before any work
    torch.set_num_threads(max(1, args.threads))
    if args.name is not None:
        from nighttrack.paths import check_name

        check_name(args.name, "--name")  # a folder of the results layout: before any work
    spec = run_spec(args)
    benchmark = load_benchmark_arg(args)
    from nighttrack.paths import check_not_input

    check_not_input(benchmark.root, args.results, "--results")  # results never land inside the dataset
    if args.sequences:
        benchmark = replace(benchmark, sequences=select_sequences(benchmark, args.sequences))
    tracker = spec.build_tracker()  # bad names and weights fail here, before any work
    spec = spec.resolved()
    run_name = args.name or spec.run_name
    failed = 0
    if args.baselines:
        for _label, other in baseline_specs(spec):
            base_summary = run_on_benchmark(other, benchmark, args, other.run_name, other.build_tracker())
            print(base_summary.text())
            failed += len(base_summary.failed)
    summary = run_on_benchmark(spec, benchmark, args, run_name, tracker)
    print(summary.text())
    if summary.failed or failed:
        failed += len(summary.failed)
        print(f"{failed} sequences failed; fix them and rerun (finished sequences are kept)")
        return 1
    if not args.no_report:
        print()
        print_report(spec, benchmark, args, run_name)
    return 0
