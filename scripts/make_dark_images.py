"""Write dark/day training or validation crops from scikit-image's photographs (offline fallback data).

Example:
    .venv/bin/python scripts/make_dark_images.py --out data/dark-train --split train --crops 8 --seed 0
"""

from __future__ import annotations

import argparse
import logging

import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--split", choices=["train", "val"], default="train")
    parser.add_argument("--crops", type=int, default=8, help="crops per photograph")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--simulator", choices=["simple", "synthdark"], default="simple")
    args = parser.parse_args()
    torch.set_num_threads(1)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from nighttrack.enhancers.darkdata import make_dark_set

    simulator = args.simulator
    if simulator == "synthdark":  # this script wires the two plug-ins; the enhancers do not import SynthDark
        from nighttrack.synthdark import simulate_night as simulator
    out = make_dark_set(args.out, args.split, args.crops, args.size, args.seed, simulator)
    print(out)


if __name__ == "__main__":
    main()
