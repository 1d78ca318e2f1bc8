"""Oracle frames between a SynthDark benchmark's night frames and its noise-free copy: where the headroom is.

``nighttrack data synth-clean-copy BENCH`` writes ``BENCH/clean`` (the noise-free exposure, sharpened,
no noise reduction or coding); ``--target camera`` writes ``BENCH/clean-camera`` (only the noise gone).
Tracking on them bounds what a denoiser can give. This script splits the first bound into its parts,
each written as a benchmark folder (``data_seq/``, ``anno/``, ``attribute_names.txt``) that ``nighttrack
eval --benchmark`` reads:

* ``luma``: the clean copy's luma (Y of OpenCV's YCrCb) with the night frame's chroma (Cr, Cb): what a
  denoiser of the luma alone could give;
* ``chroma``: the night frame's luma with the clean copy's chroma;
* ``coded``: the clean copy through the sequence's own video block coding (``video_quality`` of its
  camera in ``synthdark.json``) and stored at the benchmark's JPEG quality, as the night frames are:
  the bound without undoing the coding.

``luma`` and ``chroma`` are stored at JPEG quality 98, as the clean copy is. Example::

    .venv/bin/python scripts/oracle_frames.py runs/sd-tune-s406 --variant luma --out runs/oracle/luma
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import cv2
import numpy as np

VARIANTS = ("luma", "chroma", "coded")
#: JPEG quality of the swapped frames: the clean copy's own (near lossless).
SWAP_QUALITY = 98


def swap_planes(night: np.ndarray, clean: np.ndarray, keep_clean: str) -> np.ndarray:
    """``night`` with the ``clean`` frame's luma (``keep_clean="luma"``) or chroma (``"chroma"``).

    Both H x W x 3 uint8 BGR of one shape; planes are OpenCV's YCrCb (Y, then Cr and Cb); BGR uint8 out.
    """
    if night.shape != clean.shape:
        raise ValueError(f"frames of different shapes: {night.shape} and {clean.shape}")
    y_night, y_clean = cv2.cvtColor(night, cv2.COLOR_BGR2YCrCb), cv2.cvtColor(clean, cv2.COLOR_BGR2YCrCb)
    planes = slice(0, 1) if keep_clean == "luma" else slice(1, 3)
    y_night[..., planes] = y_clean[..., planes]
    return cv2.cvtColor(y_night, cv2.COLOR_YCrCb2BGR)


def write_variant(bench: Path, variant: str, out: Path) -> int:
    """Write ``variant`` of every frame of ``bench`` (with ``bench/clean``) into ``out``; returns frames."""
    from nighttrack.synthdark.camera import encode_jpeg, jpeg_roundtrip

    manifest = json.loads((bench / "synthdark.json").read_text())
    video = {s["name"]: int(s["camera"]["video_quality"]) for s in manifest["sequences"]}
    stored = int(manifest["preset_values"]["jpeg_quality"])
    clean_root = bench / "clean"
    if not (clean_root / "data_seq").is_dir():
        raise SystemExit(f"{clean_root}: no noise-free copy; run `nighttrack data synth-clean-copy {bench}`")
    n = 0
    for seq in sorted(p.name for p in (bench / "data_seq").iterdir() if p.is_dir()):
        dst = out / "data_seq" / seq
        dst.mkdir(parents=True, exist_ok=True)
        for frame in sorted((bench / "data_seq" / seq).glob("*.jpg")):
            clean = cv2.imread(str(clean_root / "data_seq" / seq / frame.name), cv2.IMREAD_COLOR)
            if variant == "coded":
                coded = jpeg_roundtrip(clean, video[seq]) if video[seq] else clean
                data = encode_jpeg(coded, stored)
            else:
                night = cv2.imread(str(frame), cv2.IMREAD_COLOR)
                data = encode_jpeg(swap_planes(night, clean, variant), SWAP_QUALITY)
            (dst / frame.name).write_bytes(data.tobytes())
            n += 1
    shutil.copytree(bench / "anno", out / "anno", dirs_exist_ok=True)
    shutil.copy2(bench / "attribute_names.txt", out / "attribute_names.txt")
    return n


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("benchmark", type=Path, help="a SynthDark benchmark with its clean/ copy")
    parser.add_argument("--variant", required=True, choices=VARIANTS)
    parser.add_argument("--out", required=True, type=Path, help="output benchmark folder (must not exist)")
    args = parser.parse_args(argv)
    if args.out.exists():
        raise SystemExit(f"{args.out}: exists already")
    n = write_variant(args.benchmark, args.variant, args.out)
    print(f"{n} {args.variant} frames written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
