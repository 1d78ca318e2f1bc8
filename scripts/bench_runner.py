"""Speed of the runner's executors: wall time of a benchmark run, serial vs a process pool (and dask).

Runs the same tracker (default: SiamRPN++ alex-narrow, untrained weights are fine for timing) over the
same synthetic in-memory sequences with ``executor="serial"`` (the reference, in this process) and with
``executor="process"`` (``--workers`` processes, one torch thread each), ``--repeats`` times each, and
prints the medians and the ratio serial / pool. It also checks that the results files are identical.

    .venv/bin/python scripts/bench_runner.py --workers 2 --sequences 4 --frames 30
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from nighttrack.pipeline import RunSpec
from nighttrack.runner import run_benchmark
from nighttrack.types import TrackSequence

SIZE = (240, 320)  # frame height, width (px)
SIDE = 24  # target side (px)


class Render:
    """Frame loader: a bright textured square moving over noise (picklable, deterministic)."""

    def __init__(self, speed: float):
        self.speed = speed

    def box(self, i: int) -> tuple[float, float, float, float]:
        return (40.0 + self.speed * i, 60.0 + 0.5 * self.speed * i, float(SIDE), float(SIDE))

    def __call__(self, path: Path) -> np.ndarray:
        i = int(Path(path).stem)
        rng = np.random.default_rng(i)
        frame = rng.integers(0, 60, size=(*SIZE, 3), dtype=np.uint8)
        x, y, w, h = (int(v) for v in self.box(i))
        frame[y : y + h, x : x + w] = rng.integers(150, 255, size=(h, w, 3), dtype=np.uint8)
        return frame


def sequences(count: int, frames: int) -> list[TrackSequence]:
    out = []
    for k in range(count):
        render = Render(1.0 + 0.5 * k)
        gt = np.array([render.box(i) for i in range(frames)])
        out.append(
            TrackSequence(f"seq{k}", [Path(f"seq{k}/{i:05d}.png") for i in range(frames)], gt, loader=render)
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tracker", default="siamrpnpp")
    parser.add_argument("--variant", default="alex-narrow")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--sequences", type=int, default=4)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dask", action="store_true", help="also time executor='dask' (LocalCluster)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    spec = RunSpec(tracker=args.tracker, variant=args.variant)
    seqs = sequences(args.sequences, args.frames)
    executors = ["serial", "process"] + (["dask"] if args.dask else [])
    walls: dict[str, list[float]] = {e: [] for e in executors}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for executor in executors:
                root = Path(tmp) / f"{executor}{r}"
                tic = time.perf_counter()
                run_benchmark(
                    spec, seqs, root, "bench", "t", executor=executor, workers=args.workers, progress=False
                )
                walls[executor].append(time.perf_counter() - tic)
        same = all(
            (Path(tmp) / f"serial0/bench/t/{s.name}.txt").read_bytes()
            == (Path(tmp) / f"{e}0/bench/t/{s.name}.txt").read_bytes()
            for s in seqs
            for e in executors
        )
    frames = args.sequences * args.frames
    ref = statistics.median(walls["serial"])
    from nighttrack.precision import cpu_info

    print(cpu_info().header(1) + " per worker")
    print(
        f"{spec.run_name}: {args.sequences} sequences x {args.frames} frames, medians of {args.repeats} runs"
    )
    for executor in executors:
        wall = statistics.median(walls[executor])
        ratio = ref / wall
        print(
            f"  {executor:<8} {wall:8.3f} s  {frames / wall:7.1f} fps  ratio serial/{executor}: {ratio:5.2f}x"
        )
    print(f"  results identical to serial: {same}")


if __name__ == "__main__":
    main()
