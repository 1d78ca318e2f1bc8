"""``nighttrack data synth-benchmark|synth-clean-copy|synth-pairs|realism``: generate SynthDark night
sequences (and their noise-free copy) or training pairs, or measure how much folders of frames look like
real night footage."""

from __future__ import annotations

import argparse

HELP = "SynthDark data: generate a night benchmark or noisy/clean training pairs, or measure realism"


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
    b.add_argument(
        "--force", action="store_true", help="replace an --out benchmark this command wrote (synthdark.json)"
    )
    b.set_defaults(_data_run=_run_benchmark)
    c = sub.add_parser(
        "synth-clean-copy",
        help="a benchmark's noise-free night copy in <benchmark>/clean (a perfect denoiser's oracle)",
        description="Re-render a SynthDark benchmark's night frames without sensor noise into "
        "<benchmark>/clean (the same exposures, sharpened, no noise reduction or coding; JPEG quality 98) "
        "or, with --target camera, into <benchmark>/clean-camera (the stored frames' own noise reduction, "
        "coding and JPEG quality, only the noise gone); annotations copied. Evaluate a chain on it to bound "
        "what any denoiser can give.",
    )
    c.add_argument("benchmark", help="a SynthDark benchmark folder (with synthdark.json)")
    c.add_argument(
        "--target",
        default="exposure",
        choices=["exposure", "camera"],
        help="exposure (default, into clean/) or camera (into clean-camera/): see the description",
    )
    c.add_argument("--workers", type=int, default=1, help="parallel processes (one sequence each)")
    c.set_defaults(_data_run=_run_clean_copy)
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
        choices=["sidd", "enhanced", "scene"],
        help="sidd: normally exposed noisy/clean; enhanced: dark frames brightened by a known curve; "
        "scene: search regions of rendered night scenes (as stored) and their noise-free exposure",
    )
    p.add_argument(
        "--clean-target",
        default="exposure",
        choices=["exposure", "camera"],
        help="scene mode: the clean side; exposure (default): the noise-free exposure, sharpened only; "
        "camera: the same exposure through the camera's noise reduction and coding as the noisy frame got",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--val-fraction", type=float, default=0.1, help="fraction of pairs in val/ (default 0.1)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes")
    p.add_argument(
        "--force", action="store_true", help="replace an --out folder this command wrote (pairs.json)"
    )
    p.set_defaults(_data_run=_run_pairs)
    r = sub.add_parser(
        "realism",
        help="realism statistics of folders of frames (luminance, noise, blockiness, colour cast)",
        description=(
            "Measure per frame luminance, noise sigma and its signal dependence, JPEG blockiness, "
            "chroma/luma noise and colour cast, and print median [p10, p90] over frames per folder. "
            "A folder holds frames directly or is a benchmark root with data_seq/<sequence>/."
        ),
    )
    r.add_argument("dirs", nargs="+", metavar="DIR", help="folders of frames or benchmark roots")
    r.add_argument(
        "--max-frames", type=int, default=None, help="frames per folder, spread evenly (default: all)"
    )
    r.add_argument("--stride", type=int, default=1, help="every N-th frame of each sequence (default 1)")
    r.add_argument(
        "--resize", default=None, help="also measure at WIDTHxHEIGHT, e.g. 640x360 (INTER_AREA resize)"
    )
    r.add_argument(
        "--reference",
        default=None,
        metavar="DIR",
        help="real frames: mark each statistic inside/outside their p10-p90 range",
    )
    r.add_argument("--json", default=None, metavar="FILE", help="also write the report as JSON")
    r.set_defaults(_data_run=_run_realism)


def _parse_size(text: str, option: str) -> tuple[int, int]:
    """``"WIDTHxHEIGHT"`` as (width, height); InputContractError naming ``option`` otherwise."""
    from nighttrack.errors import InputContractError

    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputContractError(f"{option}: expected WIDTHxHEIGHT such as 640x360, got {text!r}") from None
    return width, height


def _run_benchmark(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from nighttrack.errors import InputContractError
    from nighttrack.synthdark import generate_benchmark

    size = None
    if args.size:
        width, height = _parse_size(args.size, "--size")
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


def _run_clean_copy(args: argparse.Namespace) -> int:
    import time

    from nighttrack.synthdark.generate import write_clean_copy

    start = time.perf_counter()
    out = write_clean_copy(args.benchmark, workers=args.workers, target=args.target)
    print(f"noise-free copy written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def _run_pairs(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from nighttrack.synthdark import generate_pairs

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
        clean_target=args.clean_target,
    )
    print(f"{args.count} {args.mode} pairs written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def _run_realism(args: argparse.Namespace) -> int:
    import time

    from nighttrack.benchmarks.realism import NOISE_TILE, folder_stats, realism_json, realism_table
    from nighttrack.errors import InputContractError
    from nighttrack.io import atomic_write_json

    size = None
    if args.resize:
        size = _parse_size(args.resize, "--resize")
        if min(size) < NOISE_TILE:
            raise InputContractError(
                f"--resize: expected sides of at least {NOISE_TILE} pixels, got {args.resize!r}"
            )
    if args.max_frames is not None and args.max_frames < 1:
        raise InputContractError(f"--max-frames: expected an integer >= 1, got {args.max_frames}")
    if args.stride < 1:
        raise InputContractError(f"--stride: expected an integer >= 1, got {args.stride}")
    start = time.perf_counter()

    def measure(folder: str):
        return folder_stats(folder, max_frames=args.max_frames, stride=args.stride, resize=size)

    summaries = [measure(d) for d in args.dirs]
    reference = measure(args.reference) if args.reference else None
    print(realism_table(summaries, reference))
    if args.json:
        atomic_write_json(args.json, realism_json(summaries, reference))
        print(f"JSON written to {args.json}")
    frames = sum(s.frames for s in summaries) + (reference.frames if reference else 0)
    print(f"{frames} frames measured in {time.perf_counter() - start:.1f} s")
    return 0


def run(args: argparse.Namespace) -> int:
    return int(args._data_run(args) or 0)
