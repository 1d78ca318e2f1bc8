"""A tiny benchmark on disk in UAVDark135 layout A (``data_seq/<seq>/*.jpg`` + ``anno/<seq>.txt``)."""

from __future__ import annotations

from pathlib import Path

import cv2

from tests.core.runner_fixtures import render, square_box


def make_benchmark(root: Path, name: str = "toybench", sequences: int = 2, frames: int = 6) -> Path:
    """Write ``sequences`` sequences of ``frames`` PNG-rendered JPEGs; returns the benchmark folder."""
    bench = root / name
    for s in range(sequences):
        seq, speed = f"seq{s}", 1.0 + s
        folder = bench / "data_seq" / seq
        folder.mkdir(parents=True, exist_ok=True)
        lines = []
        for i in range(frames):
            cv2.imwrite(str(folder / f"{i + 1:05d}.jpg"), render(i, speed))
            lines.append(",".join(f"{v:g}" for v in square_box(i, speed)))
        (bench / "anno").mkdir(exist_ok=True)
        (bench / "anno" / f"{seq}.txt").write_text("\n".join(lines) + "\n")
    return bench
