"""``nighttrack data synth-benchmark|synth-pairs``: generate SynthDark night sequences or training pairs."""

from __future__ import annotations

import argparse

HELP = "generate SynthDark data: a night tracking benchmark or noisy/clean training pairs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="data_command", metavar="WHAT", required=True)
    b = sub.add_parser(
        "synth-benchmark",
        help="a SynthDark night tracking benchmark (UAVDark135 layout A, day copy, manifest)",
        description="Render night UAV-like sequences with known light level and noise.",
    )
    b.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    b.add_argument("--preset", default="mini", help="generation preset: mini (default) or full")
    b.add_argument("--sequences", type=int, default=None, help="number of sequences (default: the preset's)")
    b.add_argument("--frames", type=int, default=None, help="frames per sequence (default: the preset's)")
    b.add_argument(
        "--light",
        type=float,
        default=None,
        help="light level as a fraction of daylight, e.g. 0.02 (default: drawn)",
    )
    b.add_argument(
        "--size", default=None, help="frame size WIDTHxHEIGHT, e.g. 320x180 (default: the preset's)"
    )
    b.add_argument("--seed", type=int, default=0, help="random seed (same seed, byte-identical output)")
    b.add_argument(
        "--shot-model",
        choices=["poisson", "gaussian"],
        default=None,
        help="shot-noise sampler: exact Poisson or its same-variance Gaussian (default: the preset's)",
    )
    b.add_argument("--workers", type=int, default=1, help="parallel processes (one sequence each)")
    b.add_argument("--force", action="store_true", help="replace an existing --out folder")
    b.set_defaults(_data_run=_run_benchmark)
    p = sub.add_parser(
        "synth-pairs",
        help="noisy/clean crops in Restormer's input_crops/target_crops layout, with a val split",
        description="Write noisy/clean training crops for denoisers (CGDenoiser's training layout).",
    )
    p.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    p.add_argument("--count", type=int, required=True, help="number of pairs (train + val)")
    p.add_argument("--size", type=int, default=256, help="crop side in pixels (default 256)")
    p.add_argument(
        "--mode",
        default="sidd",
        choices=["sidd", "enhanced"],
        help="sidd: normally exposed noisy/clean; enhanced: dark frames brightened by a known curve",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--val-fraction", type=float, default=0.1, help="fraction of pairs in val/ (default 0.1)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes")
    p.add_argument("--force", action="store_true", help="replace an existing --out folder")
    p.set_defaults(_data_run=_run_pairs)


def _run_benchmark(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from nighttrack.benchmarks.synthdark import generate_benchmark
    from nighttrack.errors import InputContractError

    size = None
    if args.size:
        try:
            width, height = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            raise InputContractError(
                f"--size: expected WIDTHxHEIGHT such as 640x360, got {args.size!r}"
            ) from None
        if width < 16 or height < 16 or width % 2 or height % 2:
            raise InputContractError(f"--size: expected even sides of at least 16 pixels, got {args.size!r}")
        size = (width, height)
    start = time.perf_counter()
    out = generate_benchmark(
        Path(args.out),
        preset=args.preset,
        sequences=args.sequences,
        frames=args.frames,
        light=args.light,
        seed=args.seed,
        workers=args.workers,
        overwrite=args.force,
        shot_model=args.shot_model,
        size=size,
    )
    print(f"SynthDark benchmark written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def _run_pairs(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from nighttrack.benchmarks.synthdark import generate_pairs

    start = time.perf_counter()
    out = generate_pairs(
        Path(args.out),
        args.count,
        size=args.size,
        mode=args.mode,
        seed=args.seed,
        val_fraction=args.val_fraction,
        workers=args.workers,
        overwrite=args.force,
    )
    print(f"{args.count} {args.mode} pairs written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def run(args: argparse.Namespace) -> int:
    return int(args._data_run(args) or 0)
