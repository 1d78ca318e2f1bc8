"""``nighttrack enhance-eval --pairs DIR``: enhancers as images, against the daylight frame.

Scores, on a folder of ``dark/NAME.png`` + ``day/NAME.png`` pairs (``nighttrack data chain-pairs
enhancer-pairs`` or ``nighttrack data dark-images`` writes one), the mean brightness of each enhancer's
output and its PSNR and SSIM against the daylight frame. Rows: none, gamma, clahe, DCE++ with
``--ours`` weights (default: the bundled ones) at the stage default s = 12 and at s = 1, the previous
bundled ``dce/nighttrack``, each ``--extra LABEL=WEIGHTS`` and, with ``--official``, the official DCE++
checkpoint at s = 12 and s = 1.
"""

from __future__ import annotations

import argparse

HELP = "brightness, PSNR and SSIM of enhancers on dark/day pairs"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pairs", required=True, help="folder with dark/NAME.png and day/NAME.png")
    parser.add_argument("--ours", default=None, help="DCE++ weights of the 'ours' rows (default: bundled)")
    parser.add_argument(
        "--official",
        default=None,
        metavar="PTH",
        help="the official DCE++ Epoch99.pth to compare",
    )
    parser.add_argument(
        "--extra", nargs="*", default=[], metavar="LABEL=WEIGHTS", help="more DCE++ weights to compare"
    )
    parser.add_argument(
        "--json", "--out", dest="json", default=None, help="also write the rows as JSON (atomic)"
    )
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")


def _extra(items: list[str]) -> list[tuple[str, str]]:
    from nighttrack.errors import InputContractError

    out = []
    for item in items:
        label, _, weights = item.rpartition("=")
        if not label or not weights:
            raise InputContractError(f"--extra {item!r}: expected LABEL=WEIGHTS")
        out.append((label, weights))
    return out


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import torch

    from nighttrack.enhancers import build_enhancer
    from nighttrack.enhancers.evaluate import (
        daylight_brightness,
        load_dark_day_pairs,
        score_enhancer,
        scores_table,
    )
    from nighttrack.errors import MissingWeightsError
    from nighttrack.io import atomic_write_json

    torch.set_num_threads(max(1, args.threads))
    extra = _extra(args.extra)
    if args.official and not Path(args.official).is_file():
        raise MissingWeightsError(f"--official {args.official}: no such file")
    pairs = load_dark_day_pairs(args.pairs)
    stages = [
        ("none", build_enhancer("none")),
        ("gamma (adaptive)", build_enhancer("gamma")),
        ("clahe", build_enhancer("clahe")),
        ("dce ours (s=12)", build_enhancer("dce", weights=args.ours)),
        ("dce ours (s=1)", build_enhancer("dce", weights=args.ours, scale_factor=1)),
        ("dce dce/nighttrack (previous)", build_enhancer("dce", weights="dce/nighttrack")),
    ]
    stages += [(label, build_enhancer("dce", weights=weights)) for label, weights in extra]
    if args.official:
        stages += [
            ("dce official Epoch99 (s=12)", build_enhancer("dce", weights=args.official)),
            ("dce official Epoch99 (s=1)", build_enhancer("dce", weights=args.official, scale_factor=1)),
        ]
    rows = [score_enhancer(label, stage.eval(), pairs) for label, stage in stages]
    day = daylight_brightness(pairs)
    print(f"{args.pairs}: {len(pairs)} pairs; daylight mean brightness {day:.3f}")
    print(scores_table(rows))
    if args.json:
        record = {"pairs": str(args.pairs), "count": len(pairs), "day_brightness": day,
                  "rows": [r.as_dict() for r in rows]}  # fmt: skip
        atomic_write_json(args.json, record)
        print(f"wrote {args.json}")
    return 0
