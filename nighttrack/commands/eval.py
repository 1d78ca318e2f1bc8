"""``nighttrack eval``: run a chain over a benchmark (OPE), write pysot results, print the report."""

from __future__ import annotations

import argparse
import logging
from dataclasses import replace
from pathlib import Path

from nighttrack.errors import NightTrackError

from .chain_options import add_benchmark_argument, add_chain_arguments, load_benchmark_arg, run_spec
from .run_options import add_run_arguments, run_on_benchmark, select_sequences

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


def print_report(spec, benchmark, args: argparse.Namespace, run_name: str) -> None:
    """The OPE report of this run (table, JSON, plots) and the with/without comparisons that apply."""
    from nighttrack.reports import compare, report

    reports = args.results / "reports" / benchmark.name
    plots = not args.no_plots
    # a --sequences subset: the results folders hold other sequences too; skip them with a warning
    skip = bool(args.skip_bad or args.sequences)
    rep = report(args.results, benchmark, trackers=[run_name], rule=args.rule, out=reports / run_name,
                 plots=plots, skip_bad=skip)  # fmt: skip
    print(rep.table())
    for path in rep.files:
        print(f"wrote {path}")
    for label, other in companions(spec, args.results, benchmark.name):
        try:
            comp = compare(args.results, other, run_name, benchmark=benchmark, rule=args.rule,
                           out=reports / f"{run_name}_vs_{other}", plots=plots, skip_bad=skip)  # fmt: skip
        except NightTrackError as exc:  # the other run is incomplete or stale: say so, keep this report
            log.warning("no comparison with %s: %s", other, exc)
            continue
        print(f"\n{label}:")
        print(comp.table())
        for path in comp.files:
            print(f"wrote {path}")
    chain = chain_steps(spec, args.results, benchmark.name)
    if chain:
        names = [name for _label, name in chain] + [run_name]
        labels = {name: label for label, name in chain} | {run_name: "+ enhancer + denoiser"}
        try:
            comp = compare(args.results, names[0], names[1:], benchmark=benchmark, rule=args.rule,
                           labels=labels, out=reports / f"{run_name}_chain", plots=plots,
                           skip_bad=skip)  # fmt: skip
        except NightTrackError as exc:
            log.warning("no chain comparison: %s", exc)
            return
        print("\nthe chain step by step (gains over the tracker alone):")
        print(comp.table())
        for path in comp.files:
            print(f"wrote {path}")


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

    torch.set_num_threads(max(1, args.threads))
    if args.name is not None:
        from nighttrack.paths import check_name

        check_name(args.name, "--name")  # a folder of the results layout: before any work
    spec = run_spec(args)
    benchmark = load_benchmark_arg(args)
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
