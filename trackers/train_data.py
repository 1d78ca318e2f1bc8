"""Training pairs from sequences, with pysot's crop and augmentations (trackers.md §6.1-6.2).

A *pair* is a template crop (127 x 127) and a search crop (255 x 255), both BGR uint8 -> float32 0-255
CHW, plus the target box in the search crop (x1, y1, x2, y2 px) and a negative flag. Positive pairs
take two frames of one sequence at most ``frame_range`` apart; negative pairs (probability ``neg``)
take the search crop from another sequence. Crops are cut around the target with context 0.5 (the
target's context square maps to 127 px, as pysot's crop511 + centre crop does), with random scale and
shift (search: +-18 %, +-64 px), then colour (PCA offset subtracted, BGR) and motion blur.
The sampler owns a ``numpy.random.Generator`` whose state goes into checkpoints (exact resume).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from nighttrack.errors import DataFormatError, MissingDataError
from nighttrack.io import IMAGE_EXTENSIONS
from nighttrack.types import TrackSequence

log = logging.getLogger(__name__)


@dataclass
class Pair:
    template: np.ndarray  # 3 x 127 x 127 float32 BGR 0-255
    search: np.ndarray  # 3 x 255 x 255 float32 BGR 0-255
    box: np.ndarray  # (x1, y1, x2, y2) of the target in the search crop, px
    negative: bool
    template_box: np.ndarray | None = None  # (x1, y1, x2, y2) of the target in the template crop, px


def valid_frames(seq: TrackSequence) -> np.ndarray:
    """Indices of frames whose box is finite with w, h > 0."""
    gt = np.asarray(seq.groundtruth, np.float64)
    ok = np.isfinite(gt).all(axis=1) & (gt[:, 2] > 0) & (gt[:, 3] > 0)
    return np.flatnonzero(ok)


def read_got10k_train(root: str | Path) -> list[TrackSequence]:
    """GOT-10k's train layout: ``<root>/<seq>/*.jpg`` + ``groundtruth.txt`` (x,y,w,h per line, commas)."""
    root = Path(root)
    if not root.is_dir():
        raise MissingDataError(f"{root}: training folder not found")
    out = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        gt_file = d / "groundtruth.txt"
        if not gt_file.is_file():
            continue
        frames = sorted(p for p in d.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
        try:
            gt = np.loadtxt(gt_file, delimiter=",", ndmin=2, dtype=np.float64)
        except ValueError as exc:
            raise DataFormatError(f"{gt_file}: not comma-separated x,y,w,h lines ({exc})") from exc
        if gt.shape[1] != 4 or len(gt) != len(frames):
            raise DataFormatError(f"{gt_file}: {len(gt)} boxes for {len(frames)} frames (or not 4 columns)")
        out.append(TrackSequence(d.name, frames, gt))
    if not out:
        raise MissingDataError(f"{root}: no <seq>/groundtruth.txt sequences")
    return out


def motion_blur(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """pysot's blur: a cross-shaped kernel of odd size 5..45, horizontal/vertical mix at random."""
    size = int(rng.choice(np.arange(5, 46, 2)))
    kernel = np.zeros((size, size), np.float32)
    c = size // 2
    wx = rng.random()
    kernel[:, c] += 1.0 / size * wx
    kernel[c, :] += 1.0 / size * (1 - wx)
    return cv2.filter2D(image, -1, kernel)


class PairSampler:
    """Samples :class:`Pair` objects from sequences; deterministic given its generator state.

    Args:
        sequences: training sequences (frames read lazily with ``TrackSequence.frame``).
        cfg: a :class:`~nighttrack.trackers.train.TrainConfig`.
        color_pca: 3 x 3 colour matrix (RGB rows).
        seed: generator seed (each DDP rank passes seed + rank).
    """

    def __init__(self, sequences: Seq[TrackSequence], cfg, color_pca, seed: int = 0):
        self.sequences = [s for s in sequences if len(valid_frames(s)) > 0]
        if not self.sequences:
            raise MissingDataError("no training sequence has a valid box")
        self.valid = [valid_frames(s) for s in self.sequences]
        self.cfg = cfg
        self.color_pca = np.asarray(color_pca, np.float32)
        self.rng = np.random.default_rng(seed)
        self._cache: dict[tuple[int, int], np.ndarray] = {}

    def _frame(self, si: int, fi: int) -> np.ndarray:
        key = (si, fi)
        if key not in self._cache:
            if len(self._cache) > 256:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = self.sequences[si].frame(int(fi))
        return self._cache[key]

    def _crop(self, frame, box, out_size, shift, scale, blur, color):
        """Crop around ``box`` so the context square is 127 px in output units, with jitter."""
        c = self.cfg
        x, y, w, h = box
        cx, cy = x + (w - 1) / 2, y + (h - 1) / 2
        s_z = math.sqrt((w + c.context_amount * (w + h)) * (h + c.context_amount * (w + h)))
        px_per_out = s_z / c.exemplar_size  # frame px per output px
        sx = 1 + scale * self.rng.uniform(-1, 1)
        sy = 1 + scale * self.rng.uniform(-1, 1)
        dx = self.rng.uniform(-shift, shift)
        dy = self.rng.uniform(-shift, shift)
        # output pixel u maps to frame x = cx + (u - (out-1)/2 - dx) * px_per_out * sx
        ax, ay = px_per_out * sx, px_per_out * sy
        ox = cx - ((out_size - 1) / 2 + dx) * ax
        oy = cy - ((out_size - 1) / 2 + dy) * ay
        inv = np.array([[1 / ax, 0, -ox / ax], [0, 1 / ay, -oy / ay]], np.float64)
        avg = frame.reshape(-1, 3).mean(axis=0)
        patch = cv2.warpAffine(
            frame,
            inv,
            (out_size, out_size),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=tuple(float(v) for v in avg),
        )
        x1, y1 = (x - ox) / ax, (y - oy) / ay
        x2, y2 = (x + w - ox) / ax, (y + h - oy) / ay
        img = patch.astype(np.float32)
        if color and self.rng.random() < color:
            offset = self.color_pca @ self.rng.standard_normal(3).astype(np.float32)
            img = img - offset[::-1]  # BGR order
        if blur and self.rng.random() < blur:
            img = motion_blur(img, self.rng)
        return np.ascontiguousarray(img.transpose(2, 0, 1)), np.array([x1, y1, x2, y2], np.float32)

    def sample(self) -> Pair:
        c = self.cfg
        si = int(self.rng.integers(len(self.sequences)))
        frames = self.valid[si]
        k = int(self.rng.integers(len(frames)))
        ti = int(frames[k])
        negative = bool(self.rng.random() < c.neg)
        if negative:
            sj = int(self.rng.integers(len(self.sequences)))
            xi = int(self.valid[sj][int(self.rng.integers(len(self.valid[sj])))])
        else:
            sj = si
            lo, hi = np.searchsorted(frames, [ti - c.frame_range, ti + c.frame_range + 1])
            xi = int(frames[int(self.rng.integers(lo, hi))])
        tbox = self.sequences[si].groundtruth[ti]
        xbox = self.sequences[sj].groundtruth[xi]
        z, zbox = self._crop(
            self._frame(si, ti),
            tbox,
            c.exemplar_size,
            c.template_shift,
            c.template_scale,
            c.template_blur,
            c.template_color,
        )
        x, box = self._crop(
            self._frame(sj, xi),
            xbox,
            c.search_size,
            c.search_shift,
            c.search_scale,
            c.search_blur,
            c.search_color,
        )
        return Pair(z, x, box, negative, zbox)

    def batch(self, n: int, template_boxes: bool = False) -> tuple[np.ndarray, ...]:
        """n pairs stacked: templates n x 3 x 127 x 127, searches n x 3 x 255 x 255, boxes n x 4, neg n;
        with ``template_boxes`` also the template-crop boxes n x 4 (SiamGAT's template mask)."""
        pairs = [self.sample() for _ in range(n)]
        out = (
            np.stack([p.template for p in pairs]),
            np.stack([p.search for p in pairs]),
            np.stack([p.box for p in pairs]),
            np.array([p.negative for p in pairs]),
        )
        return (*out, np.stack([p.template_box for p in pairs])) if template_boxes else out
