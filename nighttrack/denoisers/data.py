"""Noisy/clean pairs for training and evaluating denoisers.

Layouts read (Restormer's, which SynthDark's ``generate_pairs`` also writes):

* ``ROOT/<split>/input_crops/*`` + ``ROOT/<split>/target_crops/*`` (SynthDark pairs),
* ``ROOT/<split>/SIDD/input_crops`` + ``.../target_crops`` (Restormer's SIDD patches),
* ``ROOT/input_crops`` + ``ROOT/target_crops`` (a bare folder pair, used as the given split).

Files pair by name (same stem in both folders). Sampling is a pure function of (seed, step, rank): a
resumed or restarted run sees exactly the batches it would have seen, with no sampler state to save.
Each sample is a paired random crop (reflect-padded when the image is smaller than the patch) with one
of the 8 flip/rotation transforms, converted BGR -> RGB, float in [0, 1], N x 3 x P x P.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from ..errors import DataFormatError, MissingDataError
from ..io import IMAGE_EXTENSIONS, read_image
from ..stage import bgr_to_tensor

log = logging.getLogger(__name__)

NOISY_DIR, CLEAN_DIR = "input_crops", "target_crops"


def _pair_dirs(root: Path, split: str) -> tuple[Path, Path] | None:
    for base in (root / split, root / split / "SIDD", root):
        if (base / NOISY_DIR).is_dir() and (base / CLEAN_DIR).is_dir():
            return base / NOISY_DIR, base / CLEAN_DIR
    return None


def find_pairs(root: str | Path, split: str = "train", required: bool = True) -> list[tuple[Path, Path]]:
    """Sorted (noisy, clean) file pairs of ``split`` under ``root`` (layouts in the module docstring).

    Raises:
        MissingDataError: no pair folders (when ``required``), or an empty folder.
        DataFormatError: a noisy file without a clean file of the same name (or the reverse).
    """
    root = Path(root)
    if not root.is_dir():
        raise MissingDataError(f"{root}: pairs folder not found")
    dirs = _pair_dirs(root, split)
    if dirs is None:
        if not required:
            return []
        raise MissingDataError(
            f"{root}: no {split}/{NOISY_DIR} + {split}/{CLEAN_DIR} folders (Restormer/SynthDark layout); "
            "make pairs with `nighttrack data synth-pairs`"
        )
    noisy_dir, clean_dir = dirs

    def files(d: Path) -> dict[str, Path]:
        return {p.stem: p for p in sorted(d.iterdir()) if p.suffix.lower() in IMAGE_EXTENSIONS}

    noisy, clean = files(noisy_dir), files(clean_dir)
    lonely = sorted(set(noisy) ^ set(clean))
    if lonely:
        first = noisy.get(lonely[0]) or clean[lonely[0]]
        other = clean_dir if lonely[0] in noisy else noisy_dir
        raise DataFormatError(f"{first}: no file of the same name in {other} ({len(lonely)} unpaired)")
    if not noisy:
        raise MissingDataError(f"{noisy_dir}: no images")
    return [(noisy[k], clean[k]) for k in sorted(noisy)]


def dihedral(a: np.ndarray, k: int) -> np.ndarray:
    """One of the 8 flip/rotation transforms of an H x W x C array (k in 0..7)."""
    a = np.rot90(a, k % 4, axes=(0, 1))
    return a[:, ::-1] if k >= 4 else a


def load_pair(noisy: Path, clean: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read one pair as BGR uint8; the two images must have the same size."""
    a, b = read_image(noisy), read_image(clean)
    if a.shape != b.shape:
        raise DataFormatError(f"{noisy}: size {a.shape[:2]} differs from {clean} {b.shape[:2]}")
    return a, b


class PairSampler:
    """Random paired crops, a pure function of (seed, step, rank).

    Args:
        pairs: (noisy, clean) paths.
        seed: run seed.
        augment: apply the 8 flip/rotation transforms.
        cache: keep decoded images in memory (the SynthDark training sets are small).
    """

    def __init__(
        self, pairs: Sequence[tuple[Path, Path]], seed: int = 0, augment: bool = True, cache: bool = True
    ):
        if not pairs:
            raise MissingDataError("no training pairs")
        self.pairs = list(pairs)
        self.seed = int(seed)
        self.augment = augment
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] | None = {} if cache else None

    def _get(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        if self._cache is not None and i in self._cache:
            return self._cache[i]
        pair = load_pair(*self.pairs[i])
        if self._cache is not None:
            self._cache[i] = pair
        return pair

    def batch(self, step: int, patch: int, size: int, rank: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
        """(noisy, clean), each ``size`` x 3 x ``patch`` x ``patch`` float RGB [0, 1]."""
        rng = np.random.default_rng([self.seed, int(step), int(rank)])
        noisy, clean = [], []
        for _ in range(size):
            a, b = self._get(int(rng.integers(len(self.pairs))))
            h, w = a.shape[:2]
            if h < patch or w < patch:
                pad = ((0, max(0, patch - h)), (0, max(0, patch - w)), (0, 0))
                a, b = np.pad(a, pad, mode="reflect"), np.pad(b, pad, mode="reflect")
                h, w = a.shape[:2]
            y, x = int(rng.integers(h - patch + 1)), int(rng.integers(w - patch + 1))
            a, b = a[y : y + patch, x : x + patch], b[y : y + patch, x : x + patch]
            k = int(rng.integers(8)) if self.augment else 0
            noisy.append(bgr_to_tensor(dihedral(a, k))[0])
            clean.append(bgr_to_tensor(dihedral(b, k))[0])
        return torch.stack(noisy), torch.stack(clean)
