"""``nighttrack audit``: per-sequence counts of the ground-truth rows the OPE rule sets disagree on."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "audit a benchmark: NaN / zero / non-positive GT rows, count mismatches, missing images"
DESCRIPTION = (
    "For each sequence: frames, annotation rows, their mismatch, NaN rows, all-zero rows, rows with "
    "w<=0 or h<=0, rows with x<=0 or y<=0, missing images (absent files or gaps in the numbering) and "
    "unreadable images (bad header; --decode decodes every frame), and the problems in words or 'ok'. "
    "Rows can fall in several columns. Every sequence is listed (--problems-only: those with problems); "
    "--json holds every sequence."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("benchmark", nargs="+", help="benchmark folder(s), pysot .json index, or names")
    parser.add_argument(
        "--problems-only", action="store_true", help="list only the sequences with problems (and the total)"
    )
    parser.add_argument("--all", action="store_true", help=argparse.SUPPRESS)  # the default now
    parser.add_argument("--decode", action="store_true", help="decode every frame (slow)")
    parser.add_argument("--no-images", action="store_true", help="skip the image checks")
    parser.add_argument("--json", type=Path, default=None, help="also write the counts as JSON here")
    parser.add_argument("--skip-bad", action="store_true", help="warn and skip unreadable sequences")


def run(args: argparse.Namespace) -> int:
    from nighttrack.benchmarks import audit_benchmark, load_benchmark
    from nighttrack.io import atomic_write_json

    reports = {}
    for i, name in enumerate(args.benchmark):
        bench = load_benchmark(name, skip_bad=args.skip_bad)
        audit = audit_benchmark(bench, check_images=not args.no_images, decode=args.decode)
        reports[bench.name] = audit.to_dict()
        if i:
            print()
        print(audit.table(all_sequences=not args.problems_only))
    if args.json is not None:
        atomic_write_json(args.json, reports if len(reports) > 1 else next(iter(reports.values())))
    return 0
