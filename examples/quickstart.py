"""Quickstart: the night-tracking chain from Python, in a few lines.

Build the enhancer -> denoiser -> tracker chain by names, run it on one sequence, score it.
With no arguments it uses SynthDark mini (generated into the cache on first use) and the bundled
weights of each part::

    python examples/quickstart.py
    python examples/quickstart.py --benchmark /data/UAVDark135 --sequence car1 --enhancer dce --denoiser cgd
"""

from __future__ import annotations

import argparse

import torch
from nighttrack.benchmarks import load_benchmark

from nighttrack.pipeline import build_pipeline


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--benchmark", default="synthdark-mini", help="path or registered name")
    parser.add_argument("--sequence", default=None, help="sequence name (default: the first)")
    parser.add_argument("--tracker", default="siamrpnpp")
    parser.add_argument("--enhancer", default="dce")
    parser.add_argument("--denoiser", default="cgd")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    # the chain by names: stages on the template and search crops, then the tracker
    pipe = build_pipeline(tracker=args.tracker, enhancer=args.enhancer, denoiser=args.denoiser)
    benchmark = load_benchmark(args.benchmark)
    sequence = benchmark[args.sequence] if args.sequence else benchmark.sequences[0]

    boxes, times = pipe.run(sequence)  # N x 4 boxes (x, y, w, h, pixels), N seconds per frame
    scores = pipe.score(sequence, boxes)  # success AUC, precision at 20 px, normalised precision

    fps = len(times) / times.sum()
    print(f"{pipe.name} on {benchmark.name}/{sequence.name}: {len(boxes)} frames at {fps:.1f} fps")
    for key, value in scores.items():
        print(f"  {key:<18} {value:.3f}")
    return scores


if __name__ == "__main__":
    main()
