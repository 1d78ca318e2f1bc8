"""What to expect on real night footage: each tracker's box on frames of one real night sequence.

Runs every tracker (and chain) named over an image folder from its initial box and writes, into the
folder given with ``--out`` (nothing else is written; keep the output local when the frames carry no
licence):

* ``strip_<chain>.jpg``: a row of frames (every ``--every``-th, whole frame scaled to ``--width``,
  brightened for viewing only) with each tracker's box in its colour and a legend;
* ``boxes_<tracker>_<chain>.txt``: that run's boxes, ``x,y,w,h`` per frame (pixels, 0-based).

Example (person11 of the real night frames, the walking person)::

    python scripts/real_night_strip.py ../shared/real-night/person11 --init 1045,515,105,375 \\
        --out /tmp/person11-strips --trackers csrt kcf mosse siamrpnpp --chains raw dce dce+cgd
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

#: Box colours (BGR) in tracker order.
COLOURS = ((0, 255, 0), (0, 200, 255), (255, 120, 0), (255, 0, 255), (0, 0, 255), (255, 255, 0))
#: Display gamma for the dark frames (viewing only; the trackers read the frames as they are).
DISPLAY_GAMMA = 0.45


def chain_parts(chain: str) -> tuple[str, str]:
    """``raw`` -> (none, none); ``dce`` -> (dce, none); ``dce+cgd`` -> (dce, cgd)."""
    parts = [p for p in chain.split("+") if p and p != "raw"]
    return (parts[0] if parts else "none"), (parts[1] if len(parts) > 1 else "none")


def run_one(tracker: str, chain: str, frames: list[np.ndarray], init) -> tuple[np.ndarray, float]:
    """Boxes (N x 4) and seconds per frame of ``tracker`` with ``chain`` over ``frames``."""
    from nighttrack.pipeline import RunSpec

    enhancer, denoiser = chain_parts(chain)
    t = RunSpec(tracker=tracker, enhancer=enhancer, denoiser=denoiser).build_tracker()
    boxes = [tuple(float(v) for v in init)]
    tic = time.perf_counter()
    t.init(frames[0], init)
    for frame in frames[1:]:
        boxes.append(tuple(float(v) for v in t.track(frame).box))
    return np.array(boxes), (time.perf_counter() - tic) / len(frames)


def strip(frames, runs: dict[str, np.ndarray], every: int, width: int) -> np.ndarray:
    """Every ``every``-th frame (and the last) scaled to ``width``, brightened, each run's box drawn."""
    lut = np.clip(((np.arange(256) / 255.0) ** DISPLAY_GAMMA) * 255 + 0.5, 0, 255).astype(np.uint8)
    picks = list(range(0, len(frames), every))
    if picks[-1] != len(frames) - 1:
        picks.append(len(frames) - 1)
    scale = width / frames[0].shape[1]
    tiles = []
    for i in picks:
        tile = cv2.resize(cv2.LUT(frames[i], lut), None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        for k, boxes in enumerate(runs.values()):
            x, y, w, h = (v * scale for v in boxes[i])
            cv2.rectangle(
                tile, (round(x), round(y)), (round(x + w), round(y + h)), COLOURS[k % len(COLOURS)], 2
            )
        cv2.putText(
            tile, f"frame {i + 1}", (6, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA
        )
        tiles.append(tile)
    cols = 4
    rows = [tiles[r : r + cols] for r in range(0, len(tiles), cols)]
    blank = np.zeros_like(tiles[0])
    grid = np.concatenate([np.concatenate(r + [blank] * (cols - len(r)), axis=1) for r in rows], axis=0)
    legend = np.zeros((34, grid.shape[1], 3), np.uint8)
    x = 8
    for k, name in enumerate(runs):
        cv2.putText(
            legend, name, (x, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, COLOURS[k % len(COLOURS)], 2, cv2.LINE_AA
        )
        x += 24 + cv2.getTextSize(name, cv2.FONT_HERSHEY_SIMPLEX, 0.7, 2)[0][0]
    return np.concatenate([legend, grid], axis=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="image folder (one sequence)")
    parser.add_argument("--init", required=True, help="initial box x,y,w,h (pixels, 0-based)")
    parser.add_argument("--out", type=Path, required=True, help="output folder (created)")
    parser.add_argument("--trackers", nargs="+", default=["csrt", "kcf", "mosse", "siamrpnpp"])
    parser.add_argument("--chains", nargs="+", default=["raw", "dce", "dce+cgd"], help="raw, dce, dce+cgd")
    parser.add_argument("--every", type=int, default=26, help="frame step of the strip (default 26)")
    parser.add_argument("--width", type=int, default=480, help="width of each frame in the strip (px)")
    parser.add_argument("--max-frames", type=int, default=None)
    args = parser.parse_args(argv)

    import torch

    from nighttrack.executors import set_threads
    from nighttrack.io import IMAGE_EXTENSIONS, atomic_write_bytes, atomic_write_text, read_image

    set_threads(1)
    torch.manual_seed(0)
    files = sorted(p for p in args.source.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
    if not files:
        print(f"{args.source}: no images", file=sys.stderr)
        return 2
    frames = [read_image(p) for p in files[: args.max_frames]]
    init = tuple(float(v) for v in args.init.split(","))
    for chain in args.chains:
        runs = {}
        for tracker in args.trackers:
            boxes, seconds = run_one(tracker, chain, frames, init)
            runs[tracker] = boxes
            text = "".join(",".join(f"{v:.2f}" for v in row) + "\n" for row in boxes)
            atomic_write_text(args.out / f"boxes_{tracker}_{chain}.txt", text)
            print(f"{tracker} {chain}: {len(frames)} frames, {1000 * seconds:.1f} ms per frame")
        ok, data = cv2.imencode(".jpg", strip(frames, runs, args.every, args.width))
        atomic_write_bytes(args.out / f"strip_{chain}.jpg", data.tobytes())
        print(f"wrote {args.out / f'strip_{chain}.jpg'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
