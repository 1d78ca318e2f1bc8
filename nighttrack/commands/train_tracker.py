"""``nighttrack train tracker {siamrpnpp,siamcar,siamgat} --data DIR ... --out DIR``: train a tracker."""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from nighttrack.types import TrackSequence

HELP = "train SiamRPN++ (or SiamCAR) from scratch on sequence pairs (resumable)"
DESCRIPTION = (
    "Train SiamRPN++ with pysot's pairs, augmentations, anchor targets and losses, from scratch. "
    "--data takes any benchmark folder nighttrack reads (e.g. SynthDark's day/ and night copies) or a "
    "GOT-10k train/ folder; give it several times. <out>/checkpoint.pt is written atomically; the same "
    "command resumes exactly. The result is <out>/model.safetensors (official keys). Under torchrun, "
    "each process trains one DDP rank."
)


#: The shared flags that set a field of the training configuration (flag dest -> field).
CONFIG_FLAGS = {"batch_size": "batch_size", "lr": "base_lr"}

#: The variant each family trains by default (siamrpnpp: alex-narrow); the training config is its name.
DEFAULT_VARIANT = {"siamcar": "r50", "siamban": "r50", "siamgat": "googlenet"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from nighttrack.trackers import trainable_trackers

    from .names import variants_help
    from .train_options import add_renamed_flag, add_training_arguments

    parser.add_argument(
        "name",
        choices=trainable_trackers(),
        help="tracker family to train (those with a training configuration in presets/train.yaml)",
    )
    parser.add_argument(
        "--variant",
        default=None,
        help=f"configuration ({variants_help()}); default: the family's (siamrpnpp: alex-narrow)",
    )
    parser.add_argument("--data", action="append", required=True, help="training sequences (repeatable)")
    parser.add_argument(
        "--preset",
        default=None,
        help="training configuration in presets/train.yaml (default siamrpnpp-cpu / siamcar / siamban / "
        "siamgat)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a training config field, e.g. --set batch_size=32 (repeatable)",
    )
    parser.add_argument("--fp32-weights", action="store_true", help="store the final weights in fp32")
    add_training_arguments(
        parser,
        out_help="output folder (checkpoint.pt, log.csv, model.safetensors)",
        batch_size=True,
        lr=True,
        precision=True,
        helps={  # pysot's configs hold no seed, precision or intervals: trackers.train.train's defaults
            "seed": "run seed (default 0)",
            "lr": "base_lr of the schedule, after the warm-up (default: the preset's)",
            "precision": "autocast precision (default fp32; auto too)",
            "checkpoint_every": "steps between checkpoints (default 50)",
            "log_every": "steps between log.csv rows (default 10)",
        },
    )
    add_renamed_flag(parser, "--config", "--preset")


def _overrides(items: list[str]) -> dict[str, object]:
    """``["k=v", ...]`` -> ``{k: v}``, values read as YAML scalars (``32``, ``0.5``, ``true``), as the
    chain options are: the typed-config reader then checks them against the config's field types."""
    import yaml

    from nighttrack.errors import ConfigError

    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value) if value.strip() else ""
        except yaml.YAMLError:
            out[key.strip()] = value.strip()
    return out


def load_training_sequences(paths: Iterable[str | Path], skip_bad: bool = True) -> list[TrackSequence]:
    """Sequences from each path: a GOT-10k ``train/`` folder, or any layout ``load_benchmark`` reads.

    Here in the app, not in the trackers plug-in: it joins the trackers' GOT-10k reader with the
    benchmarks' readers, and plug-ins do not import each other.
    """
    from nighttrack.benchmarks import load_benchmark  # here: command modules import nothing heavy at the top
    from nighttrack.trackers.train_data import read_got10k_train

    out: list[TrackSequence] = []
    for p in paths:
        path = Path(p)
        if path.is_dir() and any((d / "groundtruth.txt").is_file() for d in path.iterdir() if d.is_dir()):
            out += read_got10k_train(path)
        else:
            out += load_benchmark(p, skip_bad=skip_bad).sequences
    return out


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.errors import ConfigError
    from nighttrack.paths import check_not_input
    from nighttrack.trackers.train import train

    from .train_options import given

    for data in args.data:
        check_not_input(data, args.out, "--out")  # checkpoints never land inside the training data
    torch.set_num_threads(max(1, args.threads))
    overrides = _overrides(args.set)
    for flag, key in CONFIG_FLAGS.items():
        if getattr(args, flag) is not None:
            if key in overrides:
                raise ConfigError(f"--{flag.replace('_', '-')} and --set {key}=... both given; give one")
            overrides[key] = getattr(args, flag)
    sequences = load_training_sequences(args.data)
    final = train(
        sequences,
        args.out,
        variant=args.variant or DEFAULT_VARIANT.get(args.name, "alex-narrow"),
        preset=args.preset or (args.name if args.name in DEFAULT_VARIANT else "siamrpnpp-cpu"),
        family=args.name,
        overrides=overrides,
        **given(args, "seed", "precision", "checkpoint_every", "log_every"),
        device=args.device,
        max_steps=args.max_steps,
        half_weights=not args.fp32_weights,
        resume=args.resume,
        progress=args.progress is not False,
    )
    print(f"trained on {len(sequences)} sequences; weights: {final if final.exists() else '(not finished)'}")
    return 0
