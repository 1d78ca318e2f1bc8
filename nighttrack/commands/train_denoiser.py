"""``nighttrack train denoiser NAME --data DIR --out DIR``: train CGDenoiser (or dncnn / restormer).

Resumes from ``OUT/checkpoint.pt`` (or an earlier layout's ``OUT/checkpoints/last.pt``) when it exists.
Multi-GPU / multi-node: launch with
``torchrun --nproc_per_node=N -m nighttrack train denoiser cgd ... --device cuda``.
"""

from __future__ import annotations

import argparse

HELP = "train CGDenoiser (and reference denoisers) on noisy/clean pairs"
DESCRIPTION = __doc__


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .train_options import add_training_arguments

    parser.add_argument("name", choices=["cgd", "cgd-mkcr", "cgd-nrtc", "dncnn", "restormer"], help="network")
    parser.add_argument(
        "--data", required=True, help="pairs root (train/input_crops + train/target_crops, val/...)"
    )
    parser.add_argument("--preset", default="cpu-small", help="training preset (official, cpu-small, smoke)")
    parser.add_argument(
        "--config", default=None, help="CGD configuration (official, small, tiny); default small"
    )
    parser.add_argument(
        "--variant", default="full", choices=["full", "mkcr", "nrtc"], help="CGD ablation variant"
    )
    parser.add_argument("--val-every", type=int, default=None, help="validation interval (steps)")
    parser.add_argument("--val-limit", type=int, default=0, help="validate on the first N val pairs (0: all)")
    parser.add_argument(
        "--feature-tracker",
        default=None,
        metavar="TRACKER[/VARIANT]",
        help="frozen tracker (its bundled weights) whose backbone maps the preset's feature term compares, "
        "e.g. siamrpnpp/alex-narrow",
    )
    parser.add_argument(
        "--feature-tracker-weights",
        default=None,
        metavar="W",
        help="the feature tracker's weights (path or registered name; default: its bundled weights)",
    )
    parser.add_argument(
        "--resolution",
        default=None,
        choices=["native", "half", "quarter", "eighth"],
        help="train through the stage's resolution of that name (default: the preset's)",
    )
    parser.add_argument(
        "--feature-weight", type=float, default=None, help="override the preset's feature_weight"
    )
    parser.add_argument(
        "--task-tracker",
        default=None,
        metavar="TRACKER[/VARIANT]",
        help="frozen tracker whose own training loss on night pairs from --task-data is the preset's task "
        "term (the crops go through --task-enhancer, then the network), e.g. siamrpnpp",
    )
    parser.add_argument(
        "--task-tracker-weights", default=None, metavar="W", help="its weights (default: the bundled ones)"
    )
    parser.add_argument(
        "--task-data",
        action="append",
        default=None,
        metavar="BENCH",
        help="annotated night sequences for the task term (a benchmark folder; repeatable)",
    )
    parser.add_argument("--task-enhancer", default="dce", help="the enhancer before the denoiser (task term)")
    parser.add_argument(
        "--task-enhancer-weights", default=None, metavar="W", help="its weights (default: bundled)"
    )
    parser.add_argument("--task-batch", type=int, default=8, help="template/search pairs per task step")
    parser.add_argument("--task-weight", type=float, default=None, help="override the preset's task_weight")
    parser.add_argument(
        "--init-weights",
        default=None,
        metavar="W",
        help="start from these inference weights (path or registered name, e.g. cgd/small): a fine-tune",
    )
    add_training_arguments(
        parser,
        out_help="run folder (checkpoint.pt, log.csv, train.json, model.safetensors)",
        steps=True,
        lr=True,
        precision=True,
        helps={"lr": "peak learning rate (default: the preset's)"},
    )


def run(args: argparse.Namespace) -> int:
    import sys

    import torch

    from nighttrack.denoisers.train import train
    from nighttrack.paths import check_not_input

    from .train_options import given

    check_not_input(args.data, args.out, "--out")  # checkpoints never land inside the training data
    torch.set_num_threads(args.threads)
    features = None
    if args.feature_tracker:
        features = tracker_features(args.feature_tracker, args.device, args.feature_tracker_weights)
    task = None
    if args.task_tracker:
        if not args.task_data:
            from nighttrack.errors import ConfigError

            raise ConfigError("--task-tracker needs --task-data BENCH (annotated night sequences)")
        from nighttrack.denoisers.train import get_train_preset

        seed = args.seed if args.seed is not None else get_train_preset(args.preset).seed
        task = tracker_task(args, seed=seed)
    result = train(
        args.name,
        args.data,
        args.out,
        preset=args.preset,
        config=args.config,
        variant=args.variant,
        device=args.device,
        resume=args.resume,
        val_limit=args.val_limit,
        progress=args.progress is not False,
        command="nighttrack " + " ".join(sys.argv[1:]),
        max_steps=args.max_steps,
        **given(args, "steps", "lr", "precision", "seed", "checkpoint_every", "log_every"),
        val_every=args.val_every,
        feature_weight=args.feature_weight,
        resolution=args.resolution,
        features=features,
        task=task,
        init_weights=args.init_weights,
        task_weight=args.task_weight,
    )
    last = result.get("last") or {}
    print(f"trained {args.name}: {result['steps']} steps; last {last}")
    if "weights" in result:
        print(f"inference weights: {result['weights']}")
    return 0


def tracker_features(spec: str, device: str = "cpu", weights: str | None = None):
    """``TRACKER[/VARIANT]`` -> a frozen function: RGB [0, 1] N x 3 x H x W -> the tracker's feature maps.

    ``weights``: the tracker's checkpoint (path or registered name); ``None``: its default weights.
    The tracker (with its bundled weights, eval mode, gradients off for its parameters) sees what it
    sees in the chain: BGR 0-255 crops. Gradients still flow to the input, into the denoiser.
    """
    import torch

    from nighttrack.trackers import build_tracker

    name, _, variant = spec.partition("/")
    net = build_tracker(name, variant=variant or None, weights=weights, device=device).net.eval()
    for p in net.parameters():
        p.requires_grad_(False)

    def features(rgb: torch.Tensor):
        return net.features(rgb.flip(1) * 255.0)

    features.net = net  # type: ignore[attr-defined]  # the frozen network, for inspection
    return features


def tracker_task(args: argparse.Namespace, seed: int):
    """The task term of ``--task-tracker``: the frozen tracker's pysot loss on pairs of ``--task-data``,
    their crops (BGR 0-255) run through the frozen ``--task-enhancer`` and then the network under
    training, as the chain runs them (RGB [0, 1] between the stages)."""
    import torch

    from nighttrack.commands.train_tracker import load_training_sequences
    from nighttrack.enhancers import build_enhancer
    from nighttrack.trackers import tracker_loss

    name, _, variant = args.task_tracker.partition("/")
    loss = tracker_loss(
        load_training_sequences(args.task_data, skip_bad=False),
        name,
        variant=variant or None,
        weights=args.task_tracker_weights,
        batch=args.task_batch,
        seed=seed,
        device=args.device,
    )
    enhancer = build_enhancer(args.task_enhancer, weights=args.task_enhancer_weights).to(args.device).eval()

    def task(denoise, step: int) -> torch.Tensor:
        def chain(bgr: torch.Tensor) -> torch.Tensor:
            with torch.no_grad():
                enhanced = enhancer(bgr.flip(1) / 255.0).clamp(0, 1)
            return denoise(enhanced).flip(1) * 255.0

        return loss(chain, step)[0]

    task.loss = loss  # type: ignore[attr-defined]  # the frozen tracker's objective, for inspection
    return task
