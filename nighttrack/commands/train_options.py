"""The options every ``nighttrack train`` family shares, under one name each, written once.

``train enhancer``, ``train denoiser`` and ``train tracker`` take the same flags for the same thing:
``--out``, ``--seed``, ``--max-steps`` (this many steps in this call; the same command again
continues the run), ``--checkpoint-every``, ``--log-every``, ``--device``, ``--threads``,
``--resume/--no-resume``, ``--progress/--no-progress``, and, where the trainer has the concept,
``--steps``, ``--batch-size``, ``--lr``, ``--precision``. The hyperparameters they set have the same
names in the presets (:data:`nighttrack.training.RENAMED_HYPERPARAMETERS` lists the old ones).

A flag of earlier versions (``--iters``, ``--ckpt-every``, the tracker's ``--config``) is refused with a
one-line error naming the new flag. Not a command itself; imports nothing heavy.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping

from nighttrack.precision import PRECISIONS

#: Flags every trainer takes (their ``dest``), whatever the family.
SHARED = (
    "out",
    "seed",
    "max_steps",
    "checkpoint_every",
    "log_every",
    "device",
    "threads",
    "resume",
    "progress",
)
#: Flags a trainer takes when it has the concept (``add_training_arguments``' keywords).
OPTIONAL = ("steps", "batch_size", "lr", "precision")
#: Flags of earlier versions -> today's flag (refused with a one-line error naming it).
RENAMED_FLAGS = {"--iters": "--steps", "--ckpt-every": "--checkpoint-every"}


class _Renamed(argparse.Action):
    """A flag of an earlier version: one line naming today's flag, exit status 2 (as argparse's errors)."""

    def __init__(self, option_strings, dest, new: str, **kwargs):
        self.new = new
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"nighttrack: error: {option_string} is now {self.new}", file=sys.stderr)
        raise SystemExit(2)


def add_renamed_flag(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Refuse ``old`` (hidden from ``--help``) with a line naming ``new``: the flag it became."""
    parser.add_argument(old, action=_Renamed, new=new, dest=f"_renamed_{old.strip('-')}")


def add_training_arguments(
    parser: argparse.ArgumentParser,
    *,
    out_help: str,
    steps: bool = False,
    batch_size: bool = False,
    lr: bool = False,
    precision: bool = False,
    helps: Mapping[str, str] | None = None,
) -> None:
    """Add the shared training flags (:data:`SHARED`) and those of :data:`OPTIONAL` asked for.

    Every value defaults to ``None`` (the preset's value; ``helps`` says what that is where a trainer's
    default is not a preset field) except ``--device cpu``, ``--threads 1`` and ``--resume``.
    """
    helps = dict(helps or {})
    g = parser.add_argument_group("training (the same flags for every trainer)")
    g.add_argument("--out", required=True, help=out_help)
    g.add_argument(
        "--seed", type=int, default=None, help=helps.get("seed", "run seed (default: the preset's)")
    )
    if steps:
        g.add_argument(
            "--steps", type=int, default=None, help="total optimiser steps (default: the preset's)"
        )
    if batch_size:
        g.add_argument(
            "--batch-size", type=int, default=None, help="samples per step (default: the preset's)"
        )
    if lr:
        g.add_argument(
            "--lr", type=float, default=None, help=helps.get("lr", "learning rate (default: the preset's)")
        )
    g.add_argument(
        "--max-steps",
        type=int,
        default=None,
        metavar="N",
        help="stop after N steps in this call (checkpointed; the same command again continues the run)",
    )
    g.add_argument(
        "--checkpoint-every",
        type=int,
        default=None,
        metavar="N",
        help=helps.get("checkpoint_every", "steps between checkpoints (default: the preset's)"),
    )
    g.add_argument(
        "--log-every",
        type=int,
        default=None,
        metavar="N",
        help=helps.get("log_every", "steps between log.csv rows (default: the preset's)"),
    )
    if precision:
        g.add_argument(
            "--precision",
            choices=PRECISIONS,
            default=None,
            help=helps.get("precision", "autocast precision (default: the preset's)"),
        )
    g.add_argument(
        "--device", default="cpu", help="cpu or cuda (default cpu; under torchrun, each rank its GPU)"
    )
    g.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    g.add_argument(
        "--resume",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="continue from <out>/checkpoint.pt when it exists (default; --no-resume starts again)",
    )
    g.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None, help="progress bar (default on)"
    )
    have = {a for action in parser._actions for a in action.option_strings}
    for old, new in RENAMED_FLAGS.items():
        if new in have and old not in have:
            add_renamed_flag(parser, old, new)


def given(args: argparse.Namespace, *names: str) -> dict[str, object]:
    """``{name: value}`` of the flags among ``names`` the user gave (not ``None``)."""
    return {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
