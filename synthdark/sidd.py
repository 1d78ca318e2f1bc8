"""Readers for the real SIDD (Abdelhamed et al., CVPR 2018) noisy/clean sRGB data, kept local.

* SIDD-Medium sRGB: one folder per scene instance (e.g. ``0001_001_S6_00100_00060_3200_L/``) holding
  ``GT_SRGB_010.PNG`` / ``NOISY_SRGB_010.PNG`` (and ``_011``): :func:`read_sidd_medium` pairs them.
* Crop layout (``input_crops/`` + ``target_crops/``, as Restormer writes it): :func:`read_pairs`.
* Validation blocks: ``ValidationNoisyBlocksSrgb.mat`` / ``ValidationGtBlocksSrgb.mat``, each one
  uint8 array of 40 images x 32 blocks x 256 x 256 x 3 (RGB) under the keys of the same names:
  :func:`read_sidd_blocks`, which needs scipy (``pip install nighttrack[sidd]``).
Nothing is downloaded.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from nighttrack.errors import DataFormatError, MissingDataError

from .pairs import read_pairs

__all__ = ["read_pairs", "read_sidd_blocks", "read_sidd_medium"]

_GT = re.compile(r"^GT_SRGB_(\d+)\.png$", re.IGNORECASE)


def read_sidd_medium(root: str | os.PathLike) -> list[tuple[Path, Path]]:
    """(noisy_path, clean_path) pairs of a SIDD-Medium sRGB folder, sorted by scene folder then index.

    ``root`` is the dataset folder (scene folders below it, directly or under ``Data/``) or one scene
    folder. Every ``GT_SRGB_<k>.PNG`` needs its ``NOISY_SRGB_<k>.PNG`` beside it.

    Raises:
        MissingDataError: ``root`` does not exist or holds no ``GT_SRGB_*.PNG`` file.
        DataFormatError: a clean image without its noisy counterpart (the message names it).
    """
    root = Path(root)
    if not root.is_dir():
        raise MissingDataError(f"{root}: SIDD folder not found")
    pairs = []
    for gt in sorted(p for p in root.rglob("*") if _GT.match(p.name)):
        k = _GT.match(gt.name).group(1)
        candidates = [gt.with_name(f"NOISY_SRGB_{k}{gt.suffix}"), gt.with_name(f"NOISY_SRGB_{k}.PNG")]
        noisy = next((c for c in candidates if c.is_file()), None)
        if noisy is None:
            raise DataFormatError(f"{gt}: no NOISY_SRGB_{k}{gt.suffix} beside it")
        pairs.append((noisy, gt))
    if not pairs:
        raise MissingDataError(f"{root}: no GT_SRGB_*.PNG files (expected SIDD-Medium sRGB scene folders)")
    return pairs


def read_sidd_blocks(
    noisy_mat: str | os.PathLike, clean_mat: str | os.PathLike
) -> tuple[np.ndarray, np.ndarray]:
    """SIDD validation blocks as two N x H x W x 3 uint8 **BGR** arrays (N = images x blocks, 1280).

    Needs scipy. Raises :class:`MissingDataError` (missing file or scipy) or :class:`DataFormatError`
    (no array of the expected key, or the two arrays' shapes differ).
    """
    try:
        from scipy.io import loadmat
    except ImportError as exc:
        raise MissingDataError(
            "reading SIDD .mat blocks needs scipy: pip install 'nighttrack[sidd]'"
        ) from exc
    out = []
    for path, key in ((noisy_mat, "ValidationNoisyBlocksSrgb"), (clean_mat, "ValidationGtBlocksSrgb")):
        path = Path(path)
        if not path.is_file():
            raise MissingDataError(f"{path}: SIDD block file not found")
        try:
            data = loadmat(str(path))
        except (ValueError, OSError, NotImplementedError) as exc:
            raise DataFormatError(f"{path}: not a MATLAB .mat file scipy can read ({exc})") from exc
        arrays = [k for k in data if not k.startswith("__")]
        if key not in data:
            raise DataFormatError(f"{path}: no key '{key}' (found: {', '.join(arrays) or 'none'})")
        blocks = np.asarray(data[key])
        if blocks.ndim != 5 or blocks.shape[-1] != 3 or blocks.dtype != np.uint8:
            raise DataFormatError(
                f"{path}: '{key}' should be uint8 images x blocks x H x W x 3, "
                f"got {blocks.dtype} {blocks.shape}"
            )
        out.append(np.ascontiguousarray(blocks.reshape(-1, *blocks.shape[2:])[..., ::-1]))
    if out[0].shape != out[1].shape:
        raise DataFormatError(f"{noisy_mat} and {clean_mat}: shapes differ, {out[0].shape} vs {out[1].shape}")
    return out[0], out[1]
