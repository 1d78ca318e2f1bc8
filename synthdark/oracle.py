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

import os
import shutil
from pathlib import Path

import numpy as np

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError

from .cache import MANIFEST, read_manifest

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

    ``out`` is built beside itself and renamed into place when complete (complete or absent); it must
    not exist, or be an empty folder.

    Raises:
        InputContractError: an unknown variant, or ``out`` exists and is not empty; MissingDataError: no
            ``synthdark.json`` or no clean copy; DataFormatError: an unreadable manifest or frame.
    """
    from nighttrack.io import atomic_dir

    from .camera import encode_jpeg, jpeg_roundtrip

    if variant not in VARIANTS:
        raise InputContractError(f"oracle variant {variant!r}: expected one of {', '.join(VARIANTS)}")
    bench, out = Path(bench), Path(out)
    path = bench / MANIFEST
    if not path.is_file():
        raise MissingDataError(f"{path}: not found (expected a SynthDark benchmark)")
    manifest = read_manifest(bench)
    if manifest is None:
        raise DataFormatError(f"{path}: not a readable JSON object (expected a SynthDark manifest)")
    try:
        video = {s["name"]: int(s["camera"]["video_quality"]) for s in manifest["sequences"]}
        stored = int(manifest["preset_values"]["jpeg_quality"])
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(f"{path}: not a SynthDark manifest ({exc!r:.80})") from None
    clean_root = bench / "clean"
    if not (clean_root / "data_seq").is_dir():
        raise MissingDataError(
            f"{clean_root}: no noise-free copy; run `nighttrack data synth-clean-copy {bench}`"
        )
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise InputContractError(f"{out}: exists and is not empty; choose another folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    with atomic_dir(out) as tmp:
        for seq in sorted(p.name for p in (bench / "data_seq").iterdir() if p.is_dir()):
            if seq not in video:
                raise DataFormatError(f"{path}: no sequence {seq!r} (a folder of {bench / 'data_seq'})")
            dst = tmp / "data_seq" / seq
            dst.mkdir(parents=True)
            for frame in sorted((bench / "data_seq" / seq).glob("*.jpg")):
                clean = _read_frame(clean_root / "data_seq" / seq / frame.name)
                if variant == "coded":
                    coded = jpeg_roundtrip(clean, video[seq]) if video[seq] else clean
                    data = encode_jpeg(coded, stored)
                else:
                    data = encode_jpeg(swap_planes(_read_frame(frame), clean, variant), SWAP_QUALITY)
                (dst / frame.name).write_bytes(data.tobytes())
                n += 1
        shutil.copytree(bench / "anno", tmp / "anno")
        shutil.copy2(bench / "attribute_names.txt", tmp / "attribute_names.txt")
    return n


def _read_frame(path: Path) -> np.ndarray:
    """A BGR uint8 frame; DataFormatError naming the file when OpenCV cannot read it."""
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise DataFormatError(f"{path}: missing or not a readable image")
    return image
