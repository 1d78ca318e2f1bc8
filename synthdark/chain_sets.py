"""Training and validation sets for the chain's stages, cut from a SynthDark benchmark.

Both read a benchmark folder in UAVDark135 layout A with its ``day/`` copy (``nighttrack data
synth-benchmark``):

* :func:`enhancer_images`: every ``stride``-th night frame of every sequence, for zero-reference
  training of an enhancer (``nighttrack train enhancer dce --images OUT``);
* :func:`enhancer_pairs`: ``dark/NAME.png`` + ``day/NAME.png`` pairs (a night frame and the same frame in
  daylight), the layout ``nighttrack enhance-eval --pairs`` reads.

Frames are copied as they are (JPEG bytes for images; decoded once and written PNG for pairs), so a set
does not change when the benchmark is regenerated elsewhere.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError


def benchmark_sequences(root: str | os.PathLike) -> list[Path]:
    """The sequence folders ``root/data_seq/<name>/`` of a SynthDark benchmark, sorted by name.

    Raises:
        MissingDataError: no ``data_seq/`` folder or no sequence in it.
    """
    seq_root = Path(root) / "data_seq"
    if not seq_root.is_dir():
        raise MissingDataError(f"{seq_root}: no such folder (expected a SynthDark benchmark)")
    seqs = sorted(p for p in seq_root.iterdir() if p.is_dir())
    if not seqs:
        raise MissingDataError(f"{seq_root}: no sequence folders (expected a SynthDark benchmark)")
    return seqs


def _check_stride(stride: int) -> None:
    if stride < 1:
        raise InputContractError(f"--stride: expected an integer >= 1, got {stride}")


def enhancer_images(root: str | os.PathLike, out: str | os.PathLike, stride: int) -> int:
    """Copy every ``stride``-th night frame to ``out/<seq>_<frame>.jpg``; returns the count."""
    _check_stride(stride)
    out = Path(out)
    seqs = benchmark_sequences(root)
    out.mkdir(parents=True, exist_ok=True)
    n = 0
    for seq in seqs:
        for f in sorted(seq.glob("*.jpg"))[::stride]:
            shutil.copyfile(f, out / f"{seq.name}_{f.name}")
            n += 1
    return n


def enhancer_pairs(root: str | os.PathLike, out: str | os.PathLike, stride: int, size: int) -> int:
    """Night/day frame pairs, resized to ``size`` pixels wide (INTER_AREA; 0: as stored, height rounded to
    even), as ``out/dark/<seq>_<frame>.png`` and ``out/day/<seq>_<frame>.png`` (BGR); returns the count.

    Raises:
        MissingDataError: no ``day/`` copy of a frame; DataFormatError: an unreadable frame.
    """
    import cv2

    _check_stride(stride)
    if size < 0:
        raise InputContractError(f"--size: expected a width >= 0 (0: as stored), got {size}")
    root, out = Path(root), Path(out)
    seqs = benchmark_sequences(root)
    for sub in ("dark", "day"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    n = 0
    for seq in seqs:
        for f in sorted(seq.glob("*.jpg"))[::stride]:
            name = f"{seq.name}_{f.stem}.png"
            for sub, src in (("dark", f), ("day", root / "day" / "data_seq" / seq.name / f.name)):
                if not src.is_file():
                    raise MissingDataError(f"{src}: no such frame (the benchmark's day/ copy is needed)")
                img = cv2.imread(str(src), cv2.IMREAD_COLOR)
                if img is None:
                    raise DataFormatError(f"{src}: unreadable image")
                if size and img.shape[1] != size:
                    h = round(img.shape[0] * size / img.shape[1] / 2) * 2
                    img = cv2.resize(img, (size, h), interpolation=cv2.INTER_AREA)
                cv2.imwrite(str(out / sub / name), img)
            n += 1
    return n
