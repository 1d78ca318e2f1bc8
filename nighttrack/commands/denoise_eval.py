"""``nighttrack denoise-eval --denoiser NAME [--weights W] --data DIR``: PSNR/SSIM and ms per image.

Scores the noisy input and each denoiser asked for against the clean images of a pairs folder
(Restormer/SynthDark layout). ``--denoiser`` repeats; ``--weights`` and ``--option`` apply to the
denoiser given just before them, e.g.
``--denoiser cgd --option latent=ensemble:4 --denoiser nlm --option h=15``.
With ``--feature-tracker siamrpnpp`` each row also gets the fraction of the tracker-feature error
left (the frozen backbone's maps of the output against those of the clean image, over the noisy
input's): what a denoiser trained with the feature term optimises, and a closer proxy of tracking
than PSNR.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "PSNR/SSIM and speed of denoisers on noisy/clean pairs"
DESCRIPTION = __doc__


class _Append(argparse.Action):
    """Collect denoisers in order with the weights/options that follow each."""

    def __call__(self, parser, namespace, values, option_string=None):
        specs = getattr(namespace, "specs", None) or []
        if option_string == "--denoiser":
            specs.append({"name": values, "weights": None, "options": {}})
        elif not specs:
            parser.error(f"{option_string} must follow a --denoiser")
        elif option_string == "--weights":
            specs[-1]["weights"] = values
        else:
            key, sep, value = values.partition("=")
            if not sep:
                parser.error(f"--option expects KEY=VALUE, got {values!r}")
            specs[-1]["options"][key] = value
        namespace.specs = specs


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--denoiser", action=_Append, required=True, help="denoiser name (repeatable)")
    parser.add_argument("--weights", action=_Append, help="weights of the preceding --denoiser")
    parser.add_argument("--option", action=_Append, help="KEY=VALUE option of the preceding --denoiser")
    parser.add_argument(
        "--data", required=True, help="pairs root (train/ and val/ with input_crops, target_crops)"
    )
    parser.add_argument("--split", default="val", help="split to score (default val)")
    parser.add_argument("--limit", type=int, default=0, help="first N pairs only (0: all)")
    parser.add_argument("--json", default=None, help="also write the rows as JSON here (atomic)")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument(
        "--feature-tracker",
        default=None,
        metavar="TRACKER[/VARIANT]",
        help="also report the fraction of this frozen tracker's backbone-feature error left",
    )
    parser.add_argument(
        "--feature-tracker-weights", default=None, metavar="W", help="the feature tracker's weights"
    )
    parser.set_defaults(specs=None)


def _value(text: str):
    import yaml

    return yaml.safe_load(text)


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.denoisers import build_denoiser
    from nighttrack.denoisers.evaluate import load_split, score, table
    from nighttrack.io import atomic_write_json

    torch.set_num_threads(args.threads)
    images = load_split(args.data, args.split, args.limit)
    features = None
    if args.feature_tracker:
        from nighttrack.commands.train_denoiser import tracker_features

        features = tracker_features(args.feature_tracker, "cpu", args.feature_tracker_weights)
    rows = [score("noisy", None, images, features)]
    for spec in args.specs:
        options = {k: _value(v) for k, v in spec["options"].items()}
        stage = build_denoiser(spec["name"], weights=spec["weights"], **options).eval()
        label = spec["name"] + (f" weights={Path(spec['weights']).name}" if spec["weights"] else "")
        label += "".join(f" {k}={v}" for k, v in spec["options"].items())
        rows.append(score(label, stage, images, features))
    print(table(rows))
    if args.json:
        atomic_write_json(
            args.json, {"data": str(args.data), "split": args.split, "rows": [r.as_dict() for r in rows]}
        )
    return 0
