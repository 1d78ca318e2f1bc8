"""``nighttrack train {enhancer,denoiser,tracker} NAME ...``: dispatch to each family's trainer CLI."""

from __future__ import annotations

import argparse
import importlib

HELP = "train an enhancer, a denoiser or a tracker"

#: family -> module under nighttrack.commands providing add_arguments/run for that family.
FAMILIES = {
    "enhancer": ("train_enhancer", "zero-reference training of DCE++ / DarkLighter"),
    "denoiser": ("train_denoiser", "train CGDenoiser (and reference denoisers) on noisy/clean pairs"),
    "tracker": ("train_tracker", "train SiamRPN++ / SiamCAR on sequence pairs"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="family", metavar="FAMILY", required=True)
    for family, (module_name, help_text) in FAMILIES.items():
        try:
            module = importlib.import_module(f"nighttrack.commands.{module_name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"nighttrack.commands.{module_name}":
                raise
            continue
        p = sub.add_parser(family, help=help_text, description=getattr(module, "DESCRIPTION", help_text))
        module.add_arguments(p)
        p.set_defaults(_train_run=module.run)


def run(args: argparse.Namespace) -> int:
    return int(args._train_run(args) or 0)
