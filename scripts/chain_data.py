"""Training and validation sets for the chain's stages, cut from SynthDark benchmarks.

Two sets, both from a benchmark folder in UAVDark135 layout A with its ``day/`` copy:

* ``enhancer-images``: every ``--stride``-th night frame of every sequence, for zero-reference training
  of an enhancer (``nighttrack train enhancer dce --images OUT``);
* ``enhancer-pairs``: ``dark/NAME.png`` + ``day/NAME.png`` pairs (night frame, the same frame in
  daylight), the layout ``scripts/eval_enhancers.py --pairs`` reads.

* ``cgd-pairs``: the pairs the chain's denoiser sees: an enhancer applied to both crops of a ``scene``
  pairs folder (``nighttrack data synth-pairs --mode scene``: the stored noisy night crop and its
  noise-free exposure), optionally halved by 2 x 2 averaging for CGD's ``half`` resolution, written in
  the crop layout ``nighttrack train denoiser`` reads.

Frames are copied as they are (BGR JPEG decoded once, written PNG for pairs, JPEG bytes for images), so a
set does not change when the benchmark is regenerated elsewhere. Example::

    .venv/bin/python scripts/chain_data.py enhancer-images --benchmark runs/sd-train-s101 --stride 8 \
        --out runs/dce-images
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import cv2


def _sequences(root: Path) -> list[Path]:
    seqs = sorted(p for p in (root / "data_seq").iterdir() if p.is_dir())
    if not seqs:
        raise SystemExit(f"{root}/data_seq: no sequence folders (expected a SynthDark benchmark)")
    return seqs


def enhancer_images(root: Path, out: Path, stride: int) -> int:
    """Copy every ``stride``-th night frame to ``out/<seq>_<frame>.jpg``; returns the count."""
    out.mkdir(parents=True, exist_ok=True)
    n = 0
    for seq in _sequences(root):
        for f in sorted(seq.glob("*.jpg"))[::stride]:
            shutil.copyfile(f, out / f"{seq.name}_{f.name}")
            n += 1
    return n


def enhancer_pairs(root: Path, out: Path, stride: int, size: int) -> int:
    """Night/day frame pairs, resized to ``size`` wide (INTER_AREA), as ``out/dark`` and ``out/day`` PNGs."""
    for sub in ("dark", "day"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    n = 0
    for seq in _sequences(root):
        for f in sorted(seq.glob("*.jpg"))[::stride]:
            name = f"{seq.name}_{f.stem}.png"
            for sub, src in (("dark", f), ("day", root / "day" / "data_seq" / seq.name / f.name)):
                img = cv2.imread(str(src), cv2.IMREAD_COLOR)
                if img is None:
                    raise SystemExit(f"{src}: unreadable image")
                if size and img.shape[1] != size:
                    h = round(img.shape[0] * size / img.shape[1] / 2) * 2
                    img = cv2.resize(img, (size, h), interpolation=cv2.INTER_AREA)
                cv2.imwrite(str(out / sub / name), img)
            n += 1
    return n


def cgd_pairs(src: Path, out: Path, enhancer: str, weights: str | None, half: bool) -> int:
    """Enhance both crops of every pair of ``src`` (train and val) into ``out``; returns the count."""
    import torch
    from nighttrack.enhancers import build_enhancer
    from nighttrack.synthdark import read_pairs

    from nighttrack.stage import bgr_to_tensor, tensor_to_bgr

    torch.set_num_threads(1)
    stage = build_enhancer(enhancer, weights=weights).eval()
    n = 0
    for split in ("train", "val"):
        for sub in ("input_crops", "target_crops"):
            (out / split / sub).mkdir(parents=True, exist_ok=True)
        for noisy_path, clean_path in read_pairs(src, split):
            for sub, path in (("input_crops", noisy_path), ("target_crops", clean_path)):
                with torch.inference_mode():
                    y = stage(bgr_to_tensor(cv2.imread(str(path), cv2.IMREAD_COLOR)))
                    if half:
                        y = torch.nn.functional.avg_pool2d(y, 2)
                cv2.imwrite(str(out / split / sub / path.name), tensor_to_bgr(y))
            n += 1
    return n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["enhancer-images", "enhancer-pairs", "cgd-pairs"])
    parser.add_argument("--benchmark", type=Path, help="SynthDark benchmark folder (or scene pairs folder)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--stride", type=int, default=8, help="take every N-th frame of each sequence")
    parser.add_argument("--size", type=int, default=320, help="pairs: width in pixels (0 = as stored)")
    parser.add_argument("--enhancer", default="dce", help="cgd-pairs: the enhancer applied to both crops")
    parser.add_argument("--enhancer-weights", default=None, help="cgd-pairs: its weights (default bundled)")
    parser.add_argument("--half", action="store_true", help="cgd-pairs: halve the enhanced crops (2x2 mean)")
    args = parser.parse_args()
    if args.benchmark is None:
        parser.error("--benchmark is required")
    if args.what == "cgd-pairs":
        n = cgd_pairs(args.benchmark, args.out, args.enhancer, args.enhancer_weights, args.half)
        print(f"{args.out}: {n} pairs")
        return
    if args.what == "enhancer-images":
        n = enhancer_images(args.benchmark, args.out, args.stride)
    else:
        n = enhancer_pairs(args.benchmark, args.out, args.stride, args.size)
    print(f"{args.out}: {n} {'images' if args.what == 'enhancer-images' else 'pairs'}")


if __name__ == "__main__":
    main()
