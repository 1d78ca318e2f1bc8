"""What the chain's stages do to real night footage: numbers per stage, and an optional strip to look at.

Reads real night frames (e.g. ``../shared/real-night``: no licence, so the frames and any strip made from
them stay outside the project; only the numbers go in the docs), takes the tracker's view of each frame
(the frame resized to 640 pixels wide, the size SynthDark renders, then a centre crop of 287 x 287, the
search region of the alex presets) and runs each chain on it. Per chain it prints, as the median over
crops: mean brightness (0..1), the fraction of clipped pixels (any channel at 250 or above), the mid-tone
colour cast R/G and B/G, the wavelet noise sigma in DN (``realism.noise_sigma(skip_flat=True)``) and the
chroma blockiness at 16 px. Example::

    .venv/bin/python scripts/real_night_stages.py ../shared/real-night/person11 \
        ../shared/real-night/darktrack2021-first-frames --max-frames 24 --strip /tmp/strip.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
import torch

#: Width the frames are resized to (SynthDark's), and the side of the centre crop (the search region).
VIEW_WIDTH = 640
CROP = 287
#: A channel value at or above this counts as clipped (8 bits).
CLIP_LEVEL = 250


def tracker_view(frame: np.ndarray) -> np.ndarray:
    """The frame resized to VIEW_WIDTH wide (INTER_AREA), centre crop CROP x CROP (BGR uint8)."""
    h = round(frame.shape[0] * VIEW_WIDTH / frame.shape[1])
    small = cv2.resize(frame, (VIEW_WIDTH, h), interpolation=cv2.INTER_AREA)
    y0, x0 = max((h - CROP) // 2, 0), (VIEW_WIDTH - CROP) // 2
    return np.ascontiguousarray(small[y0 : y0 + CROP, x0 : x0 + CROP])


def run_stages(crop: np.ndarray, stages) -> np.ndarray:
    """Apply a list of stages (RGB [0, 1] N x 3 x H x W) to a BGR uint8 crop; BGR uint8 out."""
    from nighttrack.stage import bgr_to_tensor, tensor_to_bgr

    x = bgr_to_tensor(crop)
    with torch.inference_mode():
        for stage in stages:
            x = stage(x)
    return tensor_to_bgr(x)


def crop_numbers(img: np.ndarray) -> dict[str, float]:
    from nighttrack.benchmarks import realism

    cast = realism.colour_cast(img)
    return {
        "brightness": float(img.mean() / 255),
        "clipped": float((img >= CLIP_LEVEL).any(axis=2).mean()),
        "cast_rg": cast["cast_rg"],
        "cast_bg": cast["cast_bg"],
        "noise_sigma": realism.noise_sigma(img, skip_flat=True),
        "blockiness_chroma16": realism.blockiness(img)["blockiness_chroma16"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--max-frames", type=int, default=24, help="frames in all, spread over the folders")
    parser.add_argument(
        "--official-dce", type=Path, default=Path("../shared/weights/zero_dce_pp/Epoch99.pth")
    )
    parser.add_argument("--strip", type=Path, default=None, help="write a strip of 4 crops per chain here")
    args = parser.parse_args()
    torch.set_num_threads(1)
    from nighttrack.benchmarks.realism import sample_frames
    from nighttrack.enhancers import build_enhancer

    from nighttrack.denoisers import build_denoiser

    ours, cgd = build_enhancer("dce"), build_denoiser("cgd")
    chains = {"raw": [], "ours dce/night": [ours], "ours dce/night + cgd": [ours, cgd]}
    chains["previous dce/nighttrack"] = [build_enhancer("dce", weights="dce/nighttrack")]
    if args.official_dce.is_file():
        chains["official DCE++ Epoch99"] = [build_enhancer("dce", weights=args.official_dce)]
        chains["official DCE++ + cgd"] = [chains["official DCE++ Epoch99"][0], cgd]
    per = max(1, args.max_frames // len(args.folders))
    paths = [p for folder in args.folders for p in sample_frames(folder, max_frames=per)[0]]
    rows: dict[str, list[dict[str, float]]] = {name: [] for name in chains}
    tiles: dict[str, list[np.ndarray]] = {name: [] for name in chains}
    for i, path in enumerate(paths):
        crop = tracker_view(cv2.imread(str(path), cv2.IMREAD_COLOR))
        for name, stages in chains.items():
            out = run_stages(crop, stages)
            rows[name].append(crop_numbers(out))
            if i % max(1, len(paths) // 4) == 0 and len(tiles[name]) < 4:
                tiles[name].append(out)
    keys = list(next(iter(rows.values()))[0])
    print(f"{len(paths)} real night crops ({CROP} x {CROP} of the frame at {VIEW_WIDTH} wide); medians")
    print("| chain | " + " | ".join(keys) + " |")
    print("|---|" + "---|" * len(keys))
    for name, values in rows.items():
        cells = [f"{np.nanmedian([v[k] for v in values]):.3f}" for k in keys]
        print(f"| {name} | " + " | ".join(cells) + " |")
    if args.strip:
        strip = np.vstack([np.hstack(t) for t in tiles.values()])
        cv2.imwrite(str(args.strip), strip)
        print(f"strip (rows: {', '.join(tiles)}) written to {args.strip}")


if __name__ == "__main__":
    main()
