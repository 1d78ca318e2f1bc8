"""Tiny synthetic sequences and toy trackers for the runner tests (picklable: module-level classes).

A sequence is a bright square moving over a dark, textured background; frames are generated from the
frame index (no files) or written as PNG files (to test reading and corrupt frames).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from nighttrack.types import TrackResult, TrackSequence

H, W, SIDE = 48, 64, 10
#: ``RunSpec`` fields of the smallest whole chain: SiamRPN++ alex-narrow, DCE++ and the tiny CGD, random
#: weights, fp32 (builds in a second; for the precision, export and int8 tests).
TINY_CHAIN = dict(
    tracker="siamrpnpp",
    variant="alex-narrow",
    tracker_weights="random",
    enhancer="dce",
    enhancer_weights="random",
    denoiser="cgd",
    denoiser_weights="random",
    denoiser_options={"config": "tiny"},
    precision="fp32",
)


def square_box(i: int, speed: float) -> tuple[float, float, float, float]:
    """Ground truth of frame ``i``: the square's (x, y, w, h)."""
    return (4.0 + speed * i, 6.0 + 0.5 * speed * i, float(SIDE), float(SIDE))


def render(i: int, speed: float) -> np.ndarray:
    """Frame ``i``: H x W x 3 uint8 BGR, dark noise plus a bright square at :func:`square_box`."""
    rng = np.random.default_rng(i)
    frame = rng.integers(0, 40, size=(H, W, 3), dtype=np.uint8)
    x, y, w, h = (int(round(v)) for v in square_box(i, speed))
    frame[y : y + h, x : x + w] = 220
    return frame


class IndexLoader:
    """Loads frame ``<name>/<index>.png`` by rendering it (no file is read)."""

    def __init__(self, speed: float):
        self.speed = speed

    def __call__(self, path: Path) -> np.ndarray:
        return render(int(Path(path).stem), self.speed)


def memory_sequence(name: str, n: int = 8, speed: float = 2.0) -> TrackSequence:
    """A sequence rendered in memory, ``n`` frames."""
    gt = np.array([square_box(i, speed) for i in range(n)], dtype=np.float64)
    frames = [Path(name) / f"{i:05d}.png" for i in range(n)]
    return TrackSequence(name, frames, gt, loader=IndexLoader(speed))


def file_sequence(root: Path, name: str, n: int = 6, speed: float = 2.0) -> TrackSequence:
    """The same sequence written as PNG files under ``root/name``, read with the default loader."""
    import cv2

    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    frames = []
    for i in range(n):
        path = folder / f"{i + 1:05d}.png"
        cv2.imwrite(str(path), render(i, speed))
        frames.append(path)
    gt = np.array([square_box(i, speed) for i in range(n)], dtype=np.float64)
    return TrackSequence(name, frames, gt)


class CentroidTracker:
    """Finds the bright square: the box of pixels above a threshold, plus a torch-random jitter.

    The jitter (``jitter`` px, drawn from torch's global generator) makes results depend on seeding, so
    parallel-equals-serial tests really test that each sequence is seeded the same way.
    """

    def __init__(self, jitter: float = 0.0, threshold: int = 128):
        self.jitter, self.threshold = jitter, threshold
        self.size = (0.0, 0.0)
        self.calls = 0

    def init(self, frame: np.ndarray, box) -> None:
        self.size = (float(box[2]), float(box[3]))
        self.calls = 0

    def track(self, frame: np.ndarray) -> TrackResult:
        self.calls += 1
        ys, xs = np.nonzero(frame.max(axis=2) > self.threshold)
        if len(xs) == 0:
            return TrackResult((0.0, 0.0, *self.size), 0.0)
        noise = (torch.rand(2, dtype=torch.float64) - 0.5) * self.jitter
        x, y = float(xs.min()) + float(noise[0]), float(ys.min()) + float(noise[1])
        return TrackResult((x, y, *self.size), 1.0)


class CentroidFactory:
    """Picklable factory for :class:`CentroidTracker`."""

    def __init__(self, jitter: float = 0.0):
        self.jitter = jitter

    def __call__(self) -> CentroidTracker:
        return CentroidTracker(self.jitter)


class InterruptingTracker(CentroidTracker):
    """Raises KeyboardInterrupt on a given frame of one sequence (simulates Ctrl-C mid-sequence)."""

    def __init__(self, stop_on_calls: int):
        super().__init__()
        self.stop_on_calls = stop_on_calls
        self.sequences = 0

    def init(self, frame, box) -> None:
        super().init(frame, box)
        self.sequences += 1

    def track(self, frame):
        if self.sequences == 2 and self.calls + 1 == self.stop_on_calls:
            raise KeyboardInterrupt
        return super().track(frame)


class InterruptingFactory:
    def __init__(self, stop_on_calls: int = 3):
        self.stop_on_calls = stop_on_calls

    def __call__(self) -> InterruptingTracker:
        return InterruptingTracker(self.stop_on_calls)


class FailingFactory:
    """A factory whose tracker cannot be built."""

    def __call__(self):
        raise RuntimeError("no network here")
