"""Oracle frames between a SynthDark benchmark's night frames and its noise-free copy.

``nighttrack data synth-clean-copy BENCH`` writes ``BENCH/clean`` (the noise-free exposure, sharpened, no
noise reduction or coding). Tracking on it bounds what a denoiser can give; these variants split that
bound into its parts, each written as a benchmark folder (``data_seq/``, ``anno/``,
``attribute_names.txt``) that ``nighttrack eval --benchmark`` reads:

* ``luma``: the clean copy's luma (Y of OpenCV's YCrCb) with the night frame's chroma (Cr, Cb): what a
  denoiser of the luma alone could give;
* ``chroma``: the night frame's luma with the clean copy's chroma;
* ``coded``: the clean copy through the sequence's own video block coding (``video_quality`` of its
  camera in ``synthdark.json``) and stored at the benchmark's JPEG quality, as the night frames are: the
  bound without undoing the coding.

``luma`` and ``chroma`` are stored at JPEG quality 98, as the clean copy is.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

from nighttrack.errors import InputContractError, MissingDataError

#: The oracle variants, in the order of the headroom table.
VARIANTS = ("luma", "chroma", "coded")
#: JPEG quality of the swapped frames: the clean copy's own (near lossless).
SWAP_QUALITY = 98


def swap_planes(night: np.ndarray, clean: np.ndarray, keep_clean: str) -> np.ndarray:
    """``night`` with the ``clean`` frame's luma (``keep_clean="luma"``) or chroma (``"chroma"``).

    Both H x W x 3 uint8 BGR of one shape; planes are OpenCV's YCrCb (Y, then Cr and Cb); BGR uint8 out.

    Raises:
        ValueError: frames of different shapes.
    """
    import cv2

    if night.shape != clean.shape:
        raise ValueError(f"frames of different shapes: {night.shape} and {clean.shape}")
    y_night, y_clean = cv2.cvtColor(night, cv2.COLOR_BGR2YCrCb), cv2.cvtColor(clean, cv2.COLOR_BGR2YCrCb)
    planes = slice(0, 1) if keep_clean == "luma" else slice(1, 3)
    y_night[..., planes] = y_clean[..., planes]
    return cv2.cvtColor(y_night, cv2.COLOR_YCrCb2BGR)


def write_variant(bench: str | os.PathLike, variant: str, out: str | os.PathLike) -> int:
    """Write ``variant`` of every frame of ``bench`` (with ``bench/clean``) into ``out``; returns frames.

    Raises:
        InputContractError: an unknown variant; MissingDataError: no ``synthdark.json`` or no clean copy.
    """
    import cv2

    from .camera import encode_jpeg, jpeg_roundtrip

    if variant not in VARIANTS:
        raise InputContractError(f"oracle variant {variant!r}: expected one of {', '.join(VARIANTS)}")
    bench, out = Path(bench), Path(out)
    if not (bench / "synthdark.json").is_file():
        raise MissingDataError(f"{bench}/synthdark.json: not found (expected a SynthDark benchmark)")
    manifest = json.loads((bench / "synthdark.json").read_text())
    video = {s["name"]: int(s["camera"]["video_quality"]) for s in manifest["sequences"]}
    stored = int(manifest["preset_values"]["jpeg_quality"])
    clean_root = bench / "clean"
    if not (clean_root / "data_seq").is_dir():
        raise MissingDataError(
            f"{clean_root}: no noise-free copy; run `nighttrack data synth-clean-copy {bench}`"
        )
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
