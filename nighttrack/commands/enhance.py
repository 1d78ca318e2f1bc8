"""``nighttrack enhance --enhancer NAME [--weights W] INPUT OUTPUT``: an image, a folder or a video."""

from __future__ import annotations

import argparse

from nighttrack.precision import PRECISIONS

HELP = "enhance an image, a folder of images or a video with a low-light enhancer"
DESCRIPTION = (
    "Run one enhancer on whole frames. INPUT is an image (OUTPUT: a file or a folder), a folder of images "
    "(OUTPUT: a folder, same file names) or a video (OUTPUT: a video file). Grayscale, RGBA and 16-bit "
    "images are converted to 8-bit BGR with a note. Outputs are written atomically."
)


def _option(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    import yaml

    return key.strip().replace("-", "_"), yaml.safe_load(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .names import names_help

    parser.add_argument("--enhancer", required=True, help=f"enhancer name: {names_help('enhancer')}")
    parser.add_argument(
        "--weights", default=None, help="checkpoint path or registered name (default: bundled)"
    )
    parser.add_argument(
        "--option", "-o", action="append", type=_option, default=[], metavar="KEY=VALUE",
        help="stage option, e.g. -o scale_factor=1 (repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--precision",
        choices=PRECISIONS,
        default="auto",
        help="auto (default): bf16 only on CPUs with native bf16 (AMX, AVX-512 BF16), else fp32",
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("input", help="image, folder of images, or video")
    parser.add_argument("output", help="output image, folder or video")


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.enhancers import build_enhancer
    from nighttrack.enhancers.apply import enhance_path

    torch.set_num_threads(max(1, args.threads))
    stage = build_enhancer(args.enhancer, weights=args.weights, **dict(args.option))
    written = enhance_path(stage, args.input, args.output, args.precision)
    print(f"{args.enhancer}: wrote {len(written)} file(s) to {args.output}")
    return 0
