"""The runner's process pool (and dask) against its serial executor: wall time of one benchmark run, and
whether the results files are identical.

Runs the same tracker (default: SiamRPN++ alex-narrow, untrained weights are fine for timing) over the
same synthetic in-memory sequences with ``executor="serial"`` (the reference, in this process) and with
``executor="process"`` (``--workers`` processes, ``--threads`` torch threads each), the runs interleaved
round by round, ``--repeats`` rounds; prints the median wall time of each, the frames per second and the
median per-round ratio serial / pool (> 1: the pool is faster), and checks that each executor's results
files are byte-identical to the serial run's. The serial run's process, like every command's and the
pool's workers, keeps freed memory (``nighttrack.allocator``; ``NIGHTTRACK_KEEP_FREED_MEMORY=0`` leaves
this process's allocator alone).

Usage: nighttrack bench --part runner [--workers 2] [--sequences 4] [--frames 30] [--repeats 3] [--dask]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from . import add_common_arguments

HELP = "runner: serial vs a process pool (and dask), wall time of one run, results identical"
SMOKE = ["--sequences", "2", "--frames", "3", "--repeats", "1", "--warmup", "0"]

SIZE = (240, 320)  # frame height, width (px)
SIDE = 24  # target side (px)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=3, warmup=0)
    parser.add_argument("--tracker", default="siamrpnpp", help="tracker name (default siamrpnpp)")
    parser.add_argument("--variant", default="alex-narrow", help="tracker variant (default alex-narrow)")
    parser.add_argument("--workers", type=int, default=2, help="pool processes (default 2)")
    parser.add_argument("--sequences", type=int, default=4, help="synthetic sequences (default 4)")
    parser.add_argument("--frames", type=int, default=30, help="frames per sequence (default 30)")
    parser.add_argument("--dask", action="store_true", help="also time executor='dask' (LocalCluster)")


class Render:
    """Frame loader: a bright textured square moving over noise (picklable, deterministic)."""

    def __init__(self, speed: float):
        self.speed = speed

    def box(self, i: int) -> tuple[float, float, float, float]:
        """Frame ``i``'s target box (x, y, w, h px)."""
        return (40.0 + self.speed * i, 60.0 + 0.5 * self.speed * i, float(SIDE), float(SIDE))

    def __call__(self, path: Path):
        """The BGR uint8 frame of ``path`` (its stem is the frame index)."""
        import numpy as np

        i = int(Path(path).stem)
        rng = np.random.default_rng(i)
        frame = rng.integers(0, 60, size=(*SIZE, 3), dtype=np.uint8)
        x, y, w, h = (int(v) for v in self.box(i))
        frame[y : y + h, x : x + w] = rng.integers(150, 255, size=(h, w, 3), dtype=np.uint8)
        return frame


def sequences(count: int, frames: int) -> list:
    """``count`` in-memory sequences of ``frames`` frames, each target moving at its own speed."""
    import numpy as np

    from nighttrack.types import TrackSequence

    out = []
    for k in range(count):
        render = Render(1.0 + 0.5 * k)
        gt = np.array([render.box(i) for i in range(frames)])
        out.append(
            TrackSequence(f"seq{k}", [Path(f"seq{k}/{i:05d}.png") for i in range(frames)], gt, loader=render)
        )
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    import statistics
    import tempfile

    from nighttrack.errors import InputContractError, NightTrackError
    from nighttrack.pipeline import RunSpec
    from nighttrack.runner import run_benchmark
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    from . import check_positive

    check_positive(args, "workers", "sequences")
    if args.frames < 2:
        raise InputContractError(f"bench --part runner: --frames must be at least 2, got {args.frames}")
    spec = RunSpec(tracker=args.tracker, variant=args.variant)
    seqs = sequences(args.sequences, args.frames)
    executors = ["serial", "process"] + (["dask"] if args.dask else [])
    with tempfile.TemporaryDirectory(prefix="nighttrack-bench-runner.") as tmp:
        roots: dict[str, list[Path]] = {e: [] for e in executors}

        def one_run(executor: str) -> None:
            root = Path(tmp) / f"{executor}{len(roots[executor])}"
            roots[executor].append(root)
            summary = run_benchmark(
                spec,
                seqs,
                root,
                "bench",
                "t",
                executor=executor,
                workers=args.workers,
                threads=args.threads,
                progress=False,
            )
            if summary.failed:
                name, error = next(iter(summary.failed.items()))
                raise NightTrackError(f"bench --part runner: {executor} run, sequence {name}: {error}")

        rounds = interleaved_rounds_ms(
            {e: (lambda e=e: one_run(e)) for e in executors}, args.repeats, args.warmup
        )

        def results(executor: str, s) -> bytes:
            return (roots[executor][0] / "bench" / "t" / f"{s.name}.txt").read_bytes()

        same = all(results("serial", s) == results(e, s) for s in seqs for e in executors)
    frames = args.sequences * args.frames
    print(
        f"{spec.run_name}: {args.sequences} sequences x {args.frames} frames, medians of {args.repeats} "
        f"runs, {args.threads} torch thread(s) per worker"
    )
    out: dict[str, Any] = {
        "run": spec.run_name,
        "sequences": args.sequences,
        "frames": args.frames,
        "workers": args.workers,
        "repeats": args.repeats,
        "executors": {},
    }
    for executor in executors:
        wall = statistics.median(r[0] for r in rounds[executor]) / 1e3
        ratio = median_ratio(rounds["serial"], rounds[executor])
        print(
            f"  {executor:<8} {wall:8.3f} s  {frames / wall:7.1f} fps  ratio serial/{executor}: {ratio:5.2f}x"
        )
        out["executors"][executor] = {"wall_s": wall, "fps": frames / wall, "ratio_serial": ratio}
    print(f"  results identical to serial: {same}")
    out["results_identical"] = same
    return out
