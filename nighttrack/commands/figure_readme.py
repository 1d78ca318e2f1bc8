"""``nighttrack figure readme``: the README figure, a success plot of runs beside the search region of one
frame through the chain's stages (raw, then each stage's output)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--results", type=Path, default=Path("results"), help="results root (default ./results)")
    p.add_argument("--benchmark", default=None, help="benchmark folder or name (default: SynthDark mini)")
    p.add_argument(
        "--runs", nargs="+", default=None, metavar="NAME", help="runs to plot (default: all found)"
    )
    p.add_argument("--tracker", default="siamrpnpp", help="the strip's tracker (its search region)")
    p.add_argument("--enhancer", default="dce", help="the strip's enhancer (default dce)")
    p.add_argument("--denoiser", default="cgd", help="the strip's denoiser (default cgd)")
    p.add_argument("--sequence", default=None, help="sequence of the strip (default: the first)")
    p.add_argument("--sequences", nargs="+", default=None, help="score only these sequences")
    p.add_argument("--frame", type=int, default=30, help="frame index of the strip (default 30)")
    from .names import add_rule_argument

    add_rule_argument(p)


def readme_figure(curves: list[tuple[str, object]], strip, thresholds, benchmark: str, caption: str):
    """The figure: ``curves`` ``(label, success curve)`` against ``thresholds`` on the left, the BGR
    ``strip`` on the right."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.4))
    FigureCanvasAgg(fig)
    ax_plot, ax_strip = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.6]})
    for label, curve in curves:
        ax_plot.plot(thresholds, curve, label=label)
    ax_plot.set(xlabel="overlap threshold", ylabel="success rate", xlim=(0, 1), ylim=(0, 1))
    ax_plot.set_title(f"Success plot on {benchmark}")
    ax_plot.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.2), frameon=False)  # under the axes
    ax_plot.grid(alpha=0.3)
    ax_strip.imshow(np.ascontiguousarray(strip[:, :, ::-1]))
    ax_strip.set_title(caption)
    ax_strip.axis("off")
    fig.tight_layout()
    return fig


def build(args: argparse.Namespace):
    """The figure of ``args`` (``nighttrack figure readme``'s options)."""
    from dataclasses import replace

    import numpy as np
    import torch

    from nighttrack.benchmarks import SUCCESS_THRESHOLDS, load_benchmark
    from nighttrack.errors import InputContractError, MissingDataError
    from nighttrack.pipeline import RunSpec
    from nighttrack.reports import report
    from nighttrack.synthdark import default_benchmark

    from .track import stage_strip

    torch.set_num_threads(1)
    if not Path(args.results).is_dir():
        raise MissingDataError(f"--results {args.results}: no such folder (run `nighttrack eval` first)")
    benchmark = load_benchmark(args.benchmark or default_benchmark())
    if args.sequences:
        benchmark = replace(benchmark, sequences=[benchmark[name] for name in args.sequences])
    runs = args.runs
    if not runs:  # every run, less those with results for only some of the sequences (named)
        from nighttrack.reports.report import missing_sequences
        from nighttrack.results import list_trackers

        found = list_trackers(args.results, benchmark.name)
        partial = missing_sequences(args.results, benchmark, found)
        runs = [name for name in found if name not in partial]
        if found and not runs:
            raise MissingDataError(
                f"{args.results}: no run on {benchmark.name} has results for every sequence "
                f"(partial: {', '.join(partial)}; pass --runs and --sequences to plot some)"
            )
        if partial:
            print(f"left out (results for only some of the sequences): {', '.join(partial)}", file=sys.stderr)
    rep = report(
        args.results, benchmark, trackers=runs or None, rule=args.rule, skip_bad=bool(args.sequences)
    )
    if not rep.evals:
        raise MissingDataError(f"{args.results}: no runs on {benchmark.name} (run `nighttrack eval` first)")
    seq = benchmark[args.sequence] if args.sequence else benchmark.sequences[0]
    if args.frame < 0:
        raise InputContractError(f"--frame: expected an index >= 0, got {args.frame}")
    index = min(args.frame, len(seq) - 1)
    box = seq.groundtruth[index]
    if not np.isfinite(box).all():
        box = seq.groundtruth[0]
    chain = RunSpec(tracker=args.tracker, enhancer=args.enhancer, denoiser=args.denoiser).build_chain()
    strip = stage_strip(seq.frame(index), tuple(float(v) for v in box), chain)
    curves = [(f"[{ev.success_auc:.3f}] {name}", ev.success_curve) for name, ev in rep.evals.items()]
    caption = f"search region of {seq.name} frame {index}: raw, then each stage"
    for label, _ in curves:
        print(f"  {label}")
    return readme_figure(curves, strip, SUCCESS_THRESHOLDS, benchmark.name, caption)
