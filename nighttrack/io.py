"""Files: atomic writes (finished work is never half-written) and frame reading with clear errors."""

from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from .errors import DataFormatError, MissingDataError
from .paths import TEMP_PREFIX_BYTES, check_output_dir, shorten, temp_prefix

log = logging.getLogger(__name__)


@contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` in one rename.

    An exception (or Ctrl-C) inside the block removes the temporary file and leaves ``path`` as it was.
    An :class:`OSError` without a file name (a full disk raises ``ENOSPC`` from ``write``) gets ``path``
    as its ``filename``, so the one-line error names the file.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path.name), suffix=".tmp", dir=path.parent)
    except OSError as exc:
        _name_path(exc, path.parent)
        raise
    try:
        with os.fdopen(fd, mode, **kwargs) as f:
            # mkstemp makes owner-only files; give the final file the permissions open() would (0666 & ~umask)
            os.chmod(tmp, 0o666 & ~_umask())
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            _name_path(exc, path)
        raise


def _name_path(exc: OSError, path: Path) -> None:
    if exc.filename is None and type(exc).__module__ == "builtins":
        exc.filename = str(path)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return Path(path)


def atomic_write_json(path: str | os.PathLike, obj: Any, indent: int = 2) -> Path:
    """Write ``obj`` as JSON atomically (NaN written as ``NaN``, as pysot's JSON files do)."""
    return atomic_write_text(path, json.dumps(obj, indent=indent) + "\n")


#: Extensions read as frames.
IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


def to_bgr_uint8(image: np.ndarray, source: str = "image") -> np.ndarray:
    """Convert what OpenCV may return into H x W x 3 uint8 BGR, logging each conversion.

    Grayscale (H x W or H x W x 1) is replicated, BGRA drops alpha, 16-bit is scaled by 1/257,
    float in [0, 1] is scaled by 255. Anything else raises :class:`DataFormatError`.
    """
    if image.ndim == 2:
        log.info("%s: grayscale converted to BGR", source)
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (1, 3, 4):
        raise DataFormatError(f"{source}: expected H x W x 3 BGR, got shape {image.shape}")
    if image.shape[2] == 1:
        log.info("%s: single channel converted to BGR", source)
        image = np.repeat(image, 3, axis=2)
    elif image.shape[2] == 4:
        log.info("%s: BGRA converted to BGR (alpha dropped)", source)
        image = image[:, :, :3]
    if image.dtype == np.uint16:
        log.info("%s: 16-bit converted to 8-bit", source)
        image = (image.astype(np.float32) / 257.0 + 0.5).astype(np.uint8)
    elif image.dtype in (np.float32, np.float64):
        if not np.isfinite(image).all():
            raise DataFormatError(f"{source}: non-finite pixel values")
        image = (np.clip(image, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    elif image.dtype != np.uint8:
        raise DataFormatError(f"{source}: unsupported pixel type {image.dtype} (expected uint8 or uint16)")
    return np.ascontiguousarray(image)


def read_image(path: str | os.PathLike) -> np.ndarray:
    """Read a frame as H x W x 3 uint8 BGR (what ``cv2.imread`` gives), converting odd formats.

    Raises:
        MissingDataError: the file does not exist.
        DataFormatError: the file exists but OpenCV cannot decode it.
    """
    import cv2

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise MissingDataError(f"{path}: image not found")
    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise DataFormatError(f"{path}: unreadable image (not a format OpenCV can decode)")
    return to_bgr_uint8(image, path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def make_temp_dir(parent: str | os.PathLike, prefix: str) -> Path:
    """A temporary folder inside ``parent`` (to be renamed into place when complete).

    Unlike :func:`tempfile.mkdtemp` (owner-only, 0700), it gets the permissions a normal ``mkdir``
    would (0777 & ~umask), so the renamed result is readable by others as any other output. A long
    ``prefix`` is cut (:func:`nighttrack.paths.temp_prefix`), so the name never gets too long.
    """
    Path(parent).mkdir(parents=True, exist_ok=True)
    prefix = shorten(prefix, TEMP_PREFIX_BYTES + 2)
    path = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    os.chmod(path, 0o777 & ~_umask())
    return path


def replace_dir(new: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Rename the complete folder ``new`` to ``path`` (both in the same folder). An existing ``path`` is
    first moved aside into a temporary folder beside it and deleted only once ``new`` is in place (put
    back if the rename fails), so ``path`` is never missing its old or its new contents."""
    new, path = Path(new), Path(path)
    old = None
    if path.exists():
        old = Path(tempfile.mkdtemp(prefix=temp_prefix(path.name), suffix=".old", dir=path.parent))
        os.replace(path, old / "replaced")
    try:
        os.replace(new, path)
    except BaseException:
        if old is not None:
            os.replace(old / "replaced", path)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return path


@contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Build a folder in a temporary sibling; when the block succeeds it replaces ``path``.

    An exception (or Ctrl-C) removes the temporary folder and leaves ``path`` as it was, so a
    generated benchmark or dataset is either complete or absent. The temporary folder is created beside
    ``path``, never inside it; ``path`` may not be the current folder or one above it. Whether an
    existing ``path`` may be replaced is the caller's decision (see
    :func:`nighttrack.paths.check_replaceable`): it is moved aside, the new folder renamed into place,
    and only then the old one deleted.
    """
    given = path
    path = check_output_dir(path)
    tmp = make_temp_dir(path.parent, prefix=temp_prefix(path.name))
    try:
        yield tmp
        replace_dir(tmp, path)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            _name_path(exc, Path(given))  # e.g. ENOSPC from a write inside the block: name the folder
        raise
