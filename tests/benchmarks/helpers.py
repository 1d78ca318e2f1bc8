"""Tiny on-disk benchmarks and results folders built in a test's tmp_path (no committed images)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def write_image(path: Path, value: int = 0) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), np.full((4, 6, 3), value, np.uint8))


def write_boxes(path: Path, boxes, sep: str = ",") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(sep.join(str(v) for v in row) + "\n" for row in boxes))


def make_gt(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(5, 50, (n, 2))
    wh = rng.uniform(5, 30, (n, 2))
    return np.round(np.hstack([xy, wh]), 2)


def make_data_seq(
    root: Path,
    sequences: dict[str, int],
    digits: int = 5,
    start: int = 1,
    attributes: dict[str, str] | None = None,
    images: str = "data_seq",
    anno: str = "anno",
) -> dict[str, np.ndarray]:
    """``root/<images>/<seq>/<frame>.jpg`` + ``root/<anno>/<seq>.txt``; returns the ground truths."""
    gts = {}
    for k, (name, n) in enumerate(sequences.items()):
        for i in range(n):
            write_image(root / images / name / f"{start + i:0{digits}d}.jpg")
        gts[name] = make_gt(n, seed=k)
        write_boxes(root / anno / f"{name}.txt", gts[name])
        if attributes and name in attributes:
            (root / "attributes").mkdir(exist_ok=True)
            (root / "attributes" / f"{name}.txt").write_text(attributes[name])
    return gts
