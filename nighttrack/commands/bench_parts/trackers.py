"""One SiamRPN++ track step per variant in our exact and fast modes, against pysot's eager inference
(the official per-frame computation) on the same frames and weights in the same process.

Modes:

* ``reference``: pysot's eager step as the official tracker does it (fp32, BatchNorm as separate
  layers, the template adapters recomputed at every frame in the full head forward);
* ``exact``: our default tracker in fp32 (template kernels computed once at init; same boxes);
* ``fast-fp32``: ``fast=True`` (BatchNorm folded, cls/loc branches fused, channels-last), fp32;
* ``fast-bf16``: ``fast=True, precision="bf16"`` (bf16 autocast; AMX on CPUs that have it).

A run initialises every mode on the first of ``--frames`` frames (640 x 360, a textured target moving
over a textured background) and tracks the others, the modes' steps interleaved frame by frame; the
first ``--warmup`` steps of a run are tracked but not timed. For each mode: ms/step = the median over
``--repeats`` runs of the median step time of a run; ratio = the reference's ms/step / the mode's
(> 1: faster; the JSON adds ``ratio_paired``, the median over all timed steps of reference step time /
mode step time on the same frame); and the box difference over the sequence against the reference
(largest absolute coordinate difference in px, mean IoU). Weights are random (BN statistics
randomised) unless ``--weights`` names a checkpoint for a single variant; speed does not depend on them.

Usage: nighttrack bench --part trackers --variants alex,mobilev2,r50 --frames 12 --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
from typing import Any

from . import add_common_arguments

HELP = "SiamRPN++ track step, exact and fast modes, against pysot's eager step"
SMOKE = ["--variants", "alex", "--frames", "3", "--repeats", "1", "--warmup", "0"]

#: Frame size (width, height) of the synthetic sequence, in px.
FRAME_SIZE = (640, 360)
#: The modes, in the order of the table (``reference`` first: the others' ratios are against it).
MODES = ("reference", "exact", "fast-fp32", "fast-bf16")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(
        parser,
        repeats=3,
        warmup=0,
        repeats_help="runs over the frames (the modes' steps interleaved)",
        warmup_help="first steps of each run tracked but not timed",
    )
    parser.add_argument(
        "--variants",
        default="alex,mobilev2,r50",
        help="comma-separated SiamRPN++ variants (default alex,mobilev2,r50)",
    )
    parser.add_argument(
        "--frames", type=int, default=12, help="frames per run, the first is init (default 12)"
    )
    parser.add_argument("--weights", default=None, help="checkpoint for a single variant (default random)")


def pysot_eager(net: Any) -> Any:
    """The official per-frame computation around ``net`` (a SiamRPN++ network): backbone + neck on the
    search crop, then the whole RPN head (template adapters included) on the stored template features."""
    import torch

    class PysotEager(torch.nn.Module):
        def __init__(self, inner: Any):
            super().__init__()
            self.inner = inner

        def template(self, z: torch.Tensor) -> Any:
            return self.inner.features(z)

        def track(self, x: torch.Tensor, zf: Any) -> dict[str, torch.Tensor]:
            cls, loc = self.inner.rpn_head(zf, self.inner.features(x))
            return {"cls": cls, "loc": loc}

    return PysotEager(net).eval()


def randomise(net: Any, seed: int = 0) -> Any:
    """Non-trivial BN running statistics (so folding BN is really exercised); ``net`` in eval mode."""
    import torch

    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.copy_(torch.randn(m.running_mean.shape, generator=g) * 0.1)
                m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
    return net.eval()


def make_sequence(n: int, size: tuple[int, int] = FRAME_SIZE, seed: int = 0) -> tuple[list, tuple]:
    """``n`` frames (BGR uint8, ``size`` = (width, height)) of a 70 x 50 textured target moving right by
    6 px a frame over a smooth textured background, and the init box (x, y, w, h) px."""
    import cv2
    import numpy as np

    rng = np.random.default_rng(seed)
    w, h = size
    base = rng.integers(30, 120, (h // 8, w // 8, 3), dtype=np.uint8)
    background = cv2.resize(base, (w, h), interpolation=cv2.INTER_CUBIC)
    target = rng.integers(100, 255, (50, 70, 3), dtype=np.uint8)
    frames = []
    for i in range(n):
        f = background.copy()
        x, y = int(200 + 6 * i), int(150 + 2 * np.sin(i / 3) * 10)
        f[y : y + 50, x : x + 70] = target
        frames.append(f)
    return frames, (200.0, 150.0, 70.0, 50.0)


def build_modes(variant: str, weights: str | None) -> dict[str, Any]:
    """The four trackers of :data:`MODES` for one variant, sharing one set of weights."""
    import torch

    from nighttrack.trackers import build_tracker
    from nighttrack.trackers.fast import optimize_for_inference

    source = weights or "random"
    torch.manual_seed(0)
    exact = build_tracker("siamrpnpp", variant=variant, weights=source, precision="fp32")
    if weights is None:
        randomise(exact.net, seed=1)
    ref = build_tracker("siamrpnpp", variant=variant, weights=source, precision="fp32")
    ref.net = pysot_eager(exact.net)
    fast32 = build_tracker("siamrpnpp", variant=variant, weights=source, precision="fp32")
    fast32.net = optimize_for_inference(exact.net)
    fast32.channels_last = True
    fastbf = build_tracker("siamrpnpp", variant=variant, weights=source, precision="bf16")
    fastbf.net = fast32.net
    fastbf.channels_last = True
    return dict(zip(MODES, (ref, exact, fast32, fastbf)))


def time_modes(
    modes: dict[str, Any], frames: list, box: tuple, repeats: int, warmup: int
) -> tuple[dict[str, list[list[float]]], dict[str, Any]]:
    """Run every tracker of ``modes`` over ``frames`` ``repeats`` times, their steps interleaved.

    Returns:
        mode -> one list per run of the timed step times (ms), and mode -> the N x 4 boxes (x, y, w, h)
        px of the last run (every step, the untimed ones included).
    """
    import numpy as np

    from nighttrack.timing import interleaved_rounds_ms

    runs: dict[str, list[list[float]]] = {m: [] for m in modes}
    boxes: dict[str, list] = {}
    for _ in range(repeats):
        boxes = {m: [] for m in modes}
        for tracker in modes.values():
            tracker.init(frames[0], box)
        todo = {m: iter(frames[1:]) for m in modes}

        def step(mode: str, boxes: dict = boxes, todo: dict = todo) -> None:
            boxes[mode].append(modes[mode].track(next(todo[mode])).box)

        rounds = interleaved_rounds_ms(
            {m: (lambda m=m: step(m)) for m in modes}, len(frames) - 1 - warmup, warmup
        )
        for m, rs in rounds.items():
            runs[m].append([r[0] for r in rs])
    return runs, {m: np.array(b, dtype=np.float64) for m, b in boxes.items()}


def run(args: argparse.Namespace) -> dict[str, Any]:
    from nighttrack.logs import quieter

    with quieter():  # the "randomly initialised" notices of the random-weight networks
        return _measure(args)


def _measure(args: argparse.Namespace) -> dict[str, Any]:
    import numpy as np

    from nighttrack.errors import InputContractError
    from nighttrack.ope import iou_xywh
    from nighttrack.timing import median_ratio

    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    if not variants:
        raise InputContractError("bench --part trackers: --variants names nothing")
    if args.weights is not None and len(variants) > 1:
        raise InputContractError(
            f"bench --part trackers: --weights is for a single variant, --variants names {len(variants)}"
        )
    if args.frames < args.warmup + 2:
        raise InputContractError(
            f"bench --part trackers: --frames must be at least --warmup + 2 (init and one timed step), "
            f"got --frames {args.frames} --warmup {args.warmup}"
        )
    frames, box = make_sequence(args.frames)
    steps = args.frames - 1 - args.warmup
    print(
        f"{steps} timed track steps x {args.repeats} runs ({args.warmup} untimed first), "
        f"{FRAME_SIZE[0]}x{FRAME_SIZE[1]} frames"
    )
    print(f"{'variant':<12}{'mode':<11}{'ms/step':>9}{'ratio':>8}{'max |dbox| px':>15}{'mean IoU':>10}")
    rows: list[dict[str, Any]] = []
    for variant in variants:
        modes = build_modes(variant, args.weights)
        runs, boxes = time_modes(modes, frames, box, args.repeats, args.warmup)
        pooled = {m: [(t,) for run_ in rs for t in run_] for m, rs in runs.items()}
        ms_of = {m: statistics.median(statistics.median(r) for r in rs) for m, rs in runs.items()}
        for mode in modes:
            ms = ms_of[mode]
            diff = float(np.abs(boxes[mode] - boxes["reference"]).max())
            miou = float(np.mean(iou_xywh(boxes[mode], boxes["reference"])))
            ratio = ms_of["reference"] / ms
            rows.append(
                {
                    "variant": variant,
                    "mode": mode,
                    "ms_per_step": ms,
                    "ratio": ratio,
                    "ratio_paired": median_ratio(pooled["reference"], pooled[mode]),
                    "max_abs_box_diff_px": diff,
                    "mean_iou": miou,
                    "step_ms": runs[mode],
                }
            )
            print(f"{variant:<12}{mode:<11}{ms:>9.1f}{ratio:>8.2f}{diff:>15.3f}{miou:>10.3f}")
    return {"frames": args.frames, "repeats": args.repeats, "warmup": args.warmup, "rows": rows}
