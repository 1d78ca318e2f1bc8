"""``nighttrack import --from pysot|got10k|pytracking DIR``: another toolkit's results in our layout."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "read a pysot, got10k or pytracking results folder into ours (to report them beside our runs)"
DESCRIPTION = (
    "Find every run under DIR in the layout and separators of the chosen toolkit, match its files to "
    "the benchmark's sequences and write them to RESULTS/<benchmark>/<run>/ (pysot layout, with time "
    "files), so that `nighttrack report` scores published results beside ours."
)
#: Kept here so --help imports nothing heavy (see nighttrack.benchmarks.interop.TOOLKITS).
TOOLKIT_CHOICES = ("pysot", "got10k", "pytracking")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--from", dest="toolkit", required=True, choices=TOOLKIT_CHOICES, help="toolkit")
    parser.add_argument("source", type=Path, metavar="DIR", help="the toolkit's results folder (or one run)")
    parser.add_argument("--benchmark", required=True, help="benchmark folder, pysot .json index or name")
    parser.add_argument("--results", type=Path, default=Path("results"), help="our results root")
    parser.add_argument("--name", default=None, help="run name (when DIR holds one run)")
    parser.add_argument("--prefix", default="", help="prepended to every run name, e.g. pub-")
    parser.add_argument("--overwrite", action="store_true", help="replace runs that exist already")
    parser.add_argument("--skip-bad", action="store_true", help="benchmark: skip bad sequences")


def run(args: argparse.Namespace) -> int:
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.benchmarks.interop import import_results

    benchmark = load_benchmark(args.benchmark, skip_bad=args.skip_bad)
    summaries = import_results(
        args.toolkit, args.source, args.results, benchmark, args.name, args.prefix, args.overwrite
    )
    for s in summaries:
        print(s.text())
    print(
        f"imported {len(summaries)} runs from {args.source} ({args.toolkit}); score them with: "
        f"nighttrack report --results {args.results} --benchmark {args.benchmark}"
    )
    return 0
