"""Measure enhancers on dark/day pairs: mean brightness, PSNR and SSIM against the daylight frame.

The folder holds ``dark/NAME.png`` and ``day/NAME.png`` (``scripts/make_dark_images.py`` writes it).
Rows: none, gamma, clahe, our bundled DCE++ and, when ``--official`` exists (it is not in the
repository: CC BY-NC), the official Epoch99 DCE++; DCE++ at the stage default s = 12 and at s = 1.

Example:
    .venv/bin/python scripts/eval_enhancers.py --pairs runs/enh/sd-val --out runs/enh/eval.json
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path

import numpy as np
import torch

DEFAULT_OFFICIAL = (
    Path(__file__).resolve().parents[1].parent / "shared" / "weights" / "zero_dce_pp" / "Epoch99.pth"
)


def rows_to_table(rows: list[dict]) -> str:
    head = f"| {'enhancer':<28} | mean brightness | PSNR (dB) | SSIM  |"
    lines = [head, "|" + "-" * 30 + "|-----------------|-----------|-------|"]
    for r in rows:
        lines.append(f"| {r['name']:<28} | {r['brightness']:15.3f} | {r['psnr']:9.3f} | {r['ssim']:.3f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", required=True, help="folder with dark/ and day/")
    parser.add_argument("--ours", default=None, help="our DCE++ weights (default: the bundled default)")
    parser.add_argument(
        "--official", default=os.fspath(DEFAULT_OFFICIAL), help="official Epoch99.pth (optional)"
    )
    parser.add_argument(
        "--extra", nargs="*", default=[], metavar="LABEL=WEIGHTS", help="more DCE++ weights to compare"
    )
    parser.add_argument("--out", default=None, help="JSON file for the numbers (written atomically)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    logging.basicConfig(level=logging.WARNING)

    from nighttrack.enhancers import build_enhancer
    from skimage.metrics import structural_similarity

    from nighttrack.io import atomic_write_json, read_image
    from nighttrack.stage import bgr_to_tensor

    root = Path(args.pairs)
    names = sorted(p.name for p in (root / "dark").glob("*.png"))
    if not names:
        raise SystemExit(f"{root}/dark: no .png pairs")
    stages = [
        ("none", build_enhancer("none")),
        ("gamma (adaptive)", build_enhancer("gamma")),
        ("clahe", build_enhancer("clahe")),
        ("dce ours (s=12)", build_enhancer("dce", weights=args.ours)),
        ("dce ours (s=1)", build_enhancer("dce", weights=args.ours, scale_factor=1)),
        ("dce dce/nighttrack (previous)", build_enhancer("dce", weights="dce/nighttrack")),
    ]
    for item in args.extra:
        label, _, weights = item.rpartition("=")
        if not weights:
            raise SystemExit(f"--extra {item!r}: expected LABEL=WEIGHTS")
        stages.append((label, build_enhancer("dce", weights=weights)))
    official = Path(args.official)
    if official.is_file():
        stages += [
            ("dce official Epoch99 (s=12)", build_enhancer("dce", weights=official)),
            ("dce official Epoch99 (s=1)", build_enhancer("dce", weights=official, scale_factor=1)),
        ]
    else:
        print(f"note: {official} not present; the official DCE++ rows are skipped")
    pairs = [(bgr_to_tensor(read_image(root / "dark" / n)), read_image(root / "day" / n)) for n in names]
    rows = []
    for label, stage in stages:
        bright, psnr, ssim = [], [], []
        for dark, day in pairs:
            with torch.inference_mode():
                out = stage(dark)[0].permute(1, 2, 0).numpy().astype(np.float64)
            ref = day[:, :, ::-1].astype(np.float64) / 255.0
            mse = float(np.mean((out - ref) ** 2))
            bright.append(float(out.mean()))
            psnr.append(10.0 * np.log10(1.0 / max(mse, 1e-12)))
            ssim.append(float(structural_similarity(out, ref, channel_axis=2, data_range=1.0)))
        rows.append({"name": label, "brightness": float(np.mean(bright)), "psnr": float(np.mean(psnr)),
                     "ssim": float(np.mean(ssim))})  # fmt: skip
    day_mean = float(np.mean([d[:, :, ::-1].mean() / 255.0 for _, d in pairs]))
    print(f"{root}: {len(pairs)} pairs; daylight mean brightness {day_mean:.3f}")
    print(rows_to_table(rows))
    if args.out:
        atomic_write_json(
            args.out, {"pairs": str(root), "count": len(pairs), "day_brightness": day_mean, "rows": rows}
        )


if __name__ == "__main__":
    main()
