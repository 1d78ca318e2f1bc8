"""The README figure, produced by the toolkit: success plot of some runs + a raw/enhanced/denoised crop strip.

Reads existing results (run ``nighttrack eval ... --baselines`` first), scores them with
``nighttrack.reports.report``, and draws the search region of one frame through the chain's stages
with ``nighttrack track``'s ``stage_strip``. Writes one PNG (and the same as PDF).

    .venv/bin/python scripts/make_figure.py --results results --enhancer dce --denoiser cgd \
        --out docs/figures/nighttrack.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--benchmark", default=None, help="default: SynthDark mini")
    parser.add_argument("--trackers", nargs="*", default=None, help="run names (default: every run found)")
    parser.add_argument("--tracker", default="siamrpnpp")
    parser.add_argument("--enhancer", default="dce")
    parser.add_argument("--denoiser", default="cgd")
    parser.add_argument("--sequence", default=None, help="sequence of the strip (default: the first)")
    parser.add_argument("--sequences", nargs="+", default=None, help="score only these sequences")
    parser.add_argument("--frame", type=int, default=30, help="frame index of the strip (default 30)")
    parser.add_argument("--rule", default="pysot")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/nighttrack.png"))
    args = parser.parse_args()
    torch.set_num_threads(1)

    import matplotlib

    matplotlib.use("Agg")
    import cv2
    import matplotlib.pyplot as plt
    from nighttrack.benchmarks import SUCCESS_THRESHOLDS, load_benchmark
    from nighttrack.synthdark import default_benchmark

    from nighttrack.commands.track import stage_strip
    from nighttrack.pipeline import RunSpec
    from nighttrack.reports import report

    benchmark = load_benchmark(args.benchmark or default_benchmark())
    if args.sequences:
        from dataclasses import replace

        benchmark = replace(benchmark, sequences=[benchmark[name] for name in args.sequences])
    rep = report(
        args.results, benchmark, trackers=args.trackers, rule=args.rule, skip_bad=bool(args.sequences)
    )
    spec = RunSpec(tracker=args.tracker, enhancer=args.enhancer, denoiser=args.denoiser)
    chain = spec.build_chain()
    seq = benchmark[args.sequence] if args.sequence else benchmark.sequences[0]
    index = min(args.frame, len(seq) - 1)
    box = seq.groundtruth[index]
    if not np.isfinite(box).all():
        box = seq.groundtruth[0]
    strip = stage_strip(seq.frame(index), tuple(float(v) for v in box), chain)

    fig, (ax_plot, ax_strip) = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [1, 1.6]})
    for name, ev in rep.evals.items():
        ax_plot.plot(SUCCESS_THRESHOLDS, ev.success_curve, label=f"[{ev.success_auc:.3f}] {name}")
    ax_plot.set(xlabel="overlap threshold", ylabel="success rate", xlim=(0, 1), ylim=(0, 1))
    ax_plot.set_title(f"Success plot on {benchmark.name}")
    ax_plot.legend(fontsize=7, loc="lower left")
    ax_plot.grid(alpha=0.3)
    ax_strip.imshow(cv2.cvtColor(strip, cv2.COLOR_BGR2RGB))
    ax_strip.set_title(f"search region of {seq.name} frame {index}: raw, then each stage")
    ax_strip.axis("off")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    from nighttrack.io import atomic_open

    for path in (args.out, args.out.with_suffix(".pdf")):
        with atomic_open(path, "wb") as f:
            fig.savefig(f, format=path.suffix[1:], dpi=130)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
