"""Run options and helpers shared by ``eval``, ``ablate`` and ``study``: results, resume, workers, executor.

Not a command itself (it is not in the CLI's table); imports nothing heavy.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .names import add_rule_argument

#: the help of ``--init``, the first box of a sequence (``frame_sources.parse_init``), in every command
#: that takes it (``track``, ``figure strip``).
INIT_HELP = "initial box x,y,w,h (pixels, 0-based) or an annotation file (first row)"

#: CPU threads (torch and OpenCV) per process in every command. One: on a busy 2-core machine two
#: threads made ``track`` 5-10x slower than one (each step waits for a core other processes hold), and
#: parallel runs get their speed from worker processes (docs/usage.md, "Threads").
THREADS = 1


def add_run_arguments(
    parser: argparse.ArgumentParser,
    *,
    seed_flag: str = "--seed",
    sequences: bool = True,
    report: bool = True,
    plots: bool = True,
    workers_help: str = "worker processes (default 2; 1 = serial)",
) -> argparse._ArgumentGroup:
    """Execution options shared by ``eval``, ``ablate`` and ``study``: results, resume, workers, executor.

    Args:
        seed_flag: the flag of the per-sequence seed (``study light`` names it ``--run-seed``: its
            ``--seed`` is the scene seed).
        sequences: ``--sequences SEQ ...`` (run only these).
        report, plots: ``--no-report``, ``--no-plots``.
        workers_help: the help of ``--workers`` (a study says what else the workers do).

    Returns:
        The ``run`` group, for a command's own run options.
    """
    g = parser.add_argument_group("run")
    g.add_argument("--results", default="results", type=Path, help="results folder (default ./results)")
    g.add_argument("--overwrite", action="store_true", help="run complete sequences again")
    g.add_argument("--workers", type=int, default=2, help=workers_help)
    g.add_argument(
        "--threads",
        type=int,
        default=THREADS,
        help=f"torch and OpenCV threads per worker (default {THREADS})",
    )
    g.add_argument(
        "--executor",
        choices=("process", "serial", "dask"),
        default="process",
        help="process pool (default), serial, or a dask.distributed cluster",
    )
    g.add_argument("--scheduler", default=None, help="dask scheduler address (default: a LocalCluster)")
    g.add_argument(seed_flag, type=int, default=0, help="base seed of the per-sequence seeding (default 0)")
    if sequences:
        g.add_argument("--sequences", nargs="+", default=None, metavar="SEQ", help="run only these sequences")
    add_rule_argument(g, "OPE rule set of the report")
    if report:
        g.add_argument("--no-report", action="store_true", help="only run; skip the report")
    if plots:
        g.add_argument("--no-plots", action="store_true", help="report tables and JSON without the plots")
    g.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None, help="progress bar")
    return g


#: ``--bootstrap``'s default: ``nighttrack.bootstrap.DEFAULT_RESAMPLES`` (written here as well so that
#: building the parser imports no numpy; a test checks that the two agree).
BOOTSTRAP_RESAMPLES = 10_000


def add_bootstrap_arguments(
    group: argparse.ArgumentParser | argparse._ArgumentGroup,
    what: str = "bootstrap resamples for the Δ intervals",
    seed_help: str = "seed of the bootstrap (default 0)",
) -> None:
    """``--bootstrap N`` and ``--bootstrap-seed`` of the paired bootstrap intervals (``what``: the help
    before "(default 10000; 0 = off)"); :func:`check_bootstrap_arguments` checks them."""
    group.add_argument("--bootstrap", type=int, default=BOOTSTRAP_RESAMPLES, metavar="N",
                       help=f"{what} (default {BOOTSTRAP_RESAMPLES}; 0 = off)")  # fmt: skip
    group.add_argument("--bootstrap-seed", type=int, default=0, help=seed_help)


def check_bootstrap_arguments(args: argparse.Namespace) -> None:
    """Refuse a negative ``--bootstrap``."""
    from nighttrack.errors import InputContractError

    if args.bootstrap < 0:
        raise InputContractError(f"--bootstrap: expected resamples >= 0, got {args.bootstrap}")


def check_run_arguments(args: argparse.Namespace) -> None:
    """Refuse run options that contradict each other (one of them would be ignored without a word)."""
    from nighttrack.errors import InputContractError

    if getattr(args, "scheduler", None) and getattr(args, "executor", "process") != "dask":
        raise InputContractError(
            f"--scheduler is only used with --executor dask (got --executor {args.executor}); "
            "add --executor dask or drop --scheduler"
        )


def select_sequences(benchmark, names: list[str] | None) -> list:
    """The benchmark's sequences, or those named (each checked: an unknown name lists the valid ones)."""
    if not names:
        return list(benchmark.sequences)
    return [benchmark[name] for name in names]


def run_on_benchmark(spec, benchmark, args: argparse.Namespace, name: str | None = None, tracker=None):
    """Run ``spec`` over the benchmark's sequences with the run options of ``args``; returns the RunSummary.

    ``tracker`` (built from ``spec``) is used only for the manifest record; the runner builds its own.
    """
    from nighttrack.runner import run_benchmark

    check_run_arguments(args)
    run_name = name or spec.run_name
    record = spec.describe(tracker)
    return run_benchmark(
        spec,
        benchmark.sequences,
        args.results,
        benchmark.name,
        run_name,
        overwrite=args.overwrite,
        executor=args.executor,
        workers=args.workers,
        threads=args.threads,
        seed=args.seed,
        scheduler=args.scheduler,
        progress=args.progress,
        manifest=record,
    )
