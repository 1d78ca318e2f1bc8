"""``nighttrack train enhancer {dce,darklighter} --images DIR``: zero-reference training."""

from __future__ import annotations

import argparse
import shlex
import sys

HELP = "zero-reference training of DCE++ / DarkLighter on a folder of dark images"
DESCRIPTION = (
    "Train DCE++ or DarkLighter with the official zero-reference losses and optimiser on the images under "
    "--images (searched recursively). Checkpoints (<out>/checkpoint.pt) are written atomically; running the "
    "same command again resumes exactly. The result is <out>/final.safetensors (official keys)."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .train_options import add_training_arguments

    parser.add_argument("model", choices=["dce", "darklighter"], help="network to train")
    parser.add_argument("--images", required=True, help="folder of dark training images")
    parser.add_argument(
        "--preset", default=None, help="training preset (default: dce-cpu / darklighter-official)"
    )
    parser.add_argument("--crop-size", type=int, default=None, help="training crop side (pixels)")
    parser.add_argument(
        "--image-size", type=int, default=None, help="images are resized to this square at load"
    )
    add_training_arguments(
        parser,
        out_help="output folder (checkpoints, log.csv, final weights)",
        steps=True,
        batch_size=True,
        lr=True,
    )


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import torch

    from nighttrack.enhancers.train import load_train_config, train
    from nighttrack.errors import ConfigError
    from nighttrack.io import atomic_write_text

    from .train_options import given

    torch.set_num_threads(max(1, args.threads))
    preset = args.preset or ("dce-cpu" if args.model == "dce" else "darklighter-official")
    cfg = load_train_config(
        preset,
        crop_size=args.crop_size,
        image_size=args.image_size,
        **given(args, "steps", "batch_size", "lr", "seed", "checkpoint_every", "log_every"),
    )
    if cfg.model != args.model:
        raise ConfigError(f"preset '{preset}' trains {cfg.model}, not {args.model}")
    out = Path(args.out)
    from nighttrack.paths import check_not_input

    check_not_input(args.images, out, "--out")  # checkpoints never land inside the training images
    out.mkdir(parents=True, exist_ok=True)
    if Path(sys.argv[0]).name in ("nighttrack", "__main__.py"):  # the command line, not a test calling main()
        command = "nighttrack " + " ".join(shlex.quote(a) for a in sys.argv[1:])
        atomic_write_text(out / "command.txt", command + "\n")
    result = train(
        cfg,
        args.images,
        out,
        resume=args.resume,
        progress=args.progress is not False,
        max_steps=args.max_steps,
        device=args.device,
    )
    print(f"{cfg.model}: wrote {result}")
    return 0
