"""OPE table of a tracker on a SynthDark benchmark: day frames, night frames, night + enhancer, + denoiser.

Runs the chain (through the public ``nighttrack.pipeline.RunSpec`` and ``nighttrack.runner``) on the
benchmark's night sequences (``<root>``) and on its day copy (``<root>/day``), writes pysot results files
under ``--results`` and prints one Markdown row per condition (success AUC, precision at 20 px,
normalised precision, fps of the tracker step), 3 decimals. Conditions whose stage is not available
(missing weights) are reported as skipped.

Example (the table of docs/trackers.md):
    .venv/bin/python scripts/eval_tracker_synthdark.py --benchmark /path/synthdark-eval \
        --tracker-weights trackers/weights/siamrpnpp_alex_narrow_synthdark.safetensors
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmark", required=True, help="SynthDark folder (with day/)")
    parser.add_argument("--tracker", default="siamrpnpp")
    parser.add_argument("--variant", default=None)
    parser.add_argument("--tracker-weights", default=None)
    parser.add_argument("--enhancer-weights", default=None, help="DCE++ weights (default: bundled)")
    parser.add_argument("--denoiser-weights", default=None, help="CGD weights (default: bundled)")
    parser.add_argument("--results", default="results")
    parser.add_argument("--conditions", default="day,night,night+dce,night+dce+cgd")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(1)
    logging.basicConfig(level=logging.WARNING)

    from nighttrack.benchmarks import evaluate_tracker, load_benchmark

    from nighttrack.errors import NightTrackError
    from nighttrack.pipeline import RunSpec
    from nighttrack.runner import run_benchmark

    root = Path(args.benchmark)
    print("| condition | frames | success AUC | precision@20 | norm. precision | tracker fps |")
    print("|---|---|---|---|---|---|")
    for cond in args.conditions.split(","):
        parts = cond.split("+")
        bench = load_benchmark(root / "day" if parts[0] == "day" else root)
        enhancer = "dce" if "dce" in parts else "none"
        denoiser = "cgd" if "cgd" in parts else "none"
        spec = RunSpec(
            tracker=args.tracker,
            variant=args.variant,
            tracker_weights=args.tracker_weights,
            enhancer=enhancer,
            denoiser=denoiser,
            enhancer_weights=args.enhancer_weights if enhancer != "none" else None,
            denoiser_weights=args.denoiser_weights if denoiser != "none" else None,
        )
        name = f"{args.tracker}-{cond}"
        try:
            spec.build_tracker()
        except NightTrackError as exc:
            print(f"| {cond} | – | skipped: {exc} | | | |")
            continue
        run_benchmark(
            spec,
            bench.sequences,
            args.results,
            bench.name,
            name,
            executor="serial" if args.workers <= 1 else "process",
            workers=args.workers,
            progress=False,
        )
        ev = evaluate_tracker(bench, args.results, name, rule="pysot")
        fps = ev.timed_frames / ev.time_s if ev.time_s else float("nan")
        frames = sum(len(s) for s in bench.sequences)
        print(
            f"| {cond} | {frames} | {ev.success_auc:.3f} | {ev.precision_20:.3f} | "
            f"{ev.norm_precision_20:.3f} | {fps:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
