"""``nighttrack train denoiser NAME --data DIR --out DIR``: train CGDenoiser (or dncnn / restormer).

Resumes from ``OUT/checkpoints/last.pt`` when it exists. Multi-GPU / multi-node: launch with
``torchrun --nproc_per_node=N -m nighttrack train denoiser cgd ... --device cuda``.
"""

from __future__ import annotations

import argparse

from nighttrack.precision import PRECISIONS

HELP = "train CGDenoiser (and reference denoisers) on noisy/clean pairs"
DESCRIPTION = __doc__


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=["cgd", "cgd-mkcr", "cgd-nrtc", "dncnn", "restormer"], help="network")
    parser.add_argument(
        "--data", required=True, help="pairs root (train/input_crops + train/target_crops, val/...)"
    )
    parser.add_argument("--out", required=True, help="run folder (checkpoints, log.csv, model.safetensors)")
    parser.add_argument("--preset", default="cpu-small", help="training preset (official, cpu-small, smoke)")
    parser.add_argument(
        "--config", default=None, help="CGD configuration (official, small, tiny); default small"
    )
    parser.add_argument(
        "--variant", default="full", choices=["full", "mkcr", "nrtc"], help="CGD ablation variant"
    )
    parser.add_argument("--iters", type=int, default=None, help="override the preset's iterations")
    parser.add_argument(
        "--precision", default=None, choices=PRECISIONS, help="autocast precision (default: the preset's)"
    )
    parser.add_argument("--seed", type=int, default=None, help="override the preset's seed")
    parser.add_argument("--ckpt-every", type=int, default=None, help="checkpoint interval (iterations)")
    parser.add_argument("--val-every", type=int, default=None, help="validation interval (iterations)")
    parser.add_argument("--val-limit", type=int, default=0, help="validate on the first N val pairs (0: all)")
    parser.add_argument("--device", default="cpu", help="cpu or cuda")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument(
        "--no-resume", action="store_true", help="start from scratch even if a checkpoint exists"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import sys

    import torch

    from nighttrack.denoisers.train import train

    torch.set_num_threads(args.threads)
    result = train(
        args.name,
        args.data,
        args.out,
        preset=args.preset,
        config=args.config,
        variant=args.variant,
        device=args.device,
        resume=not args.no_resume,
        val_limit=args.val_limit,
        progress=not args.no_progress,
        command="nighttrack " + " ".join(sys.argv[1:]),
        iters=args.iters,
        precision=args.precision,
        seed=args.seed,
        ckpt_every=args.ckpt_every,
        val_every=args.val_every,
    )
    last = result.get("last") or {}
    print(f"trained {args.name}: {result['steps']} iterations; last {last}")
    if "weights" in result:
        print(f"inference weights: {result['weights']}")
    return 0
