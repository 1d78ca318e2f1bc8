"""Speed of one track step per SiamRPN++ configuration: faithful eager reference vs exact vs fast modes.

Modes, all run in this process on the same frames and weights:

* ``reference``: pysot's eager inference as the official tracker does it (fp32, BatchNorm as separate
  layers, the template adapters recomputed at every frame in the full head forward);
* ``exact``: our default tracker (fp32, template kernels computed once at init; same boxes);
* ``fast-fp32``: ``fast=True`` (BatchNorm folded, cls/loc branches fused, channels-last), fp32;
* ``fast-bf16``: ``fast=True, precision="bf16"`` (bf16 autocast; AMX on CPUs that have it).

For each mode: the median per-step time over ``--frames`` frames, median over ``--repeats`` runs (modes
interleaved within each run), its ratio to the reference (reference time / mode time: > 1 is faster),
and the box difference over the sequence against the reference (largest absolute coordinate difference
in px, mean IoU). Weights are random (BN statistics randomised) unless ``--weights`` is given; speed does
not depend on them.

Example:
    .venv/bin/python scripts/bench_trackers.py --variants alex,mobilev2,r50 --frames 12 --repeats 3
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time

import numpy as np
import torch


class PysotEager(torch.nn.Module):
    """The official per-frame computation: backbone + neck on the search crop, then the whole RPN head
    (template adapters included) on stored template features."""

    def __init__(self, net):
        super().__init__()
        self.inner = net

    def template(self, z):
        return self.inner.features(z)

    def track(self, x, zf):
        cls, loc = self.inner.rpn_head(zf, self.inner.features(x))
        return {"cls": cls, "loc": loc}


def randomise(net: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    """Non-trivial BN statistics, so that folding BN is really exercised."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.copy_(torch.randn(m.running_mean.shape, generator=g) * 0.1)
                m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
    return net.eval()


def make_sequence(n: int, size=(640, 360), seed: int = 0):
    """A textured target moving over a textured background: frames BGR uint8, init box."""
    rng = np.random.default_rng(seed)
    w, h = size
    base = rng.integers(30, 120, (h // 8, w // 8, 3), dtype=np.uint8)
    import cv2

    background = cv2.resize(base, (w, h), interpolation=cv2.INTER_CUBIC)
    target = rng.integers(100, 255, (50, 70, 3), dtype=np.uint8)
    frames = []
    for i in range(n):
        f = background.copy()
        x, y = int(200 + 6 * i), int(150 + 2 * np.sin(i / 3) * 10)
        f[y : y + 50, x : x + 70] = target
        frames.append(f)
    return frames, (200.0, 150.0, 70.0, 50.0)


def iou(a, b) -> float:
    ax2, ay2, bx2, by2 = a[0] + a[2], a[1] + a[3], b[0] + b[2], b[1] + b[3]
    iw = max(0.0, min(ax2, bx2) - max(a[0], b[0]))
    ih = max(0.0, min(ay2, by2) - max(a[1], b[1]))
    inter = iw * ih
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def run(tracker, frames, box):
    tracker.init(frames[0], box)
    boxes, times = [], []
    for f in frames[1:]:
        t0 = time.perf_counter()
        boxes.append(tracker.track(f).box)
        times.append(time.perf_counter() - t0)
    return np.array(boxes), statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default="alex,mobilev2,r50")
    parser.add_argument("--frames", type=int, default=12, help="frames per run (first is init)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--weights", default=None, help="checkpoint for a single variant")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    logging.getLogger("nighttrack").setLevel(logging.ERROR)  # "randomly initialised" notices

    from nighttrack.trackers import build_tracker
    from nighttrack.trackers.fast import optimize_for_inference

    frames, box = make_sequence(args.frames)
    from nighttrack.precision import cpu_info

    print(f"{cpu_info().header(args.threads)}; {args.frames - 1} track steps x {args.repeats}")
    print(f"{'variant':<12}{'mode':<11}{'ms/step':>9}{'ratio':>8}{'max |dbox| px':>15}{'mean IoU':>10}")
    for variant in args.variants.split(","):
        torch.manual_seed(0)
        exact = build_tracker("siamrpnpp", variant=variant, weights=args.weights or "random")
        if args.weights is None:
            randomise(exact.net, seed=1)
        ref = build_tracker("siamrpnpp", variant=variant, weights=args.weights or "random")
        ref.net = PysotEager(exact.net).eval()
        fast32 = build_tracker("siamrpnpp", variant=variant, weights=args.weights or "random")
        fast32.net = optimize_for_inference(exact.net)
        fast32.channels_last = True
        fastbf = build_tracker(
            "siamrpnpp", variant=variant, weights=args.weights or "random", precision="bf16"
        )
        fastbf.net = fast32.net
        fastbf.channels_last = True
        modes = {"reference": ref, "exact": exact, "fast-fp32": fast32, "fast-bf16": fastbf}
        times: dict[str, list[float]] = {m: [] for m in modes}
        boxes: dict[str, np.ndarray] = {}
        for _ in range(args.repeats):
            for name, tracker in modes.items():
                b, t = run(tracker, frames, box)
                times[name].append(t)
                boxes[name] = b
        ref_ms = statistics.median(times["reference"]) * 1e3
        for name in modes:
            ms = statistics.median(times[name]) * 1e3
            diff = float(np.abs(boxes[name] - boxes["reference"]).max())
            miou = float(np.mean([iou(a, b) for a, b in zip(boxes[name], boxes["reference"])]))
            print(f"{variant:<12}{name:<11}{ms:>9.1f}{ref_ms / ms:>8.2f}{diff:>15.3f}{miou:>10.3f}")


if __name__ == "__main__":
    main()
