"""Files: atomic writes (finished work is never half-written), checked input reads, strict frame decoding.

Every input file (annotation, results, times, attribute flags, JSON index, frame, checkpoint) is read
through :func:`read_input_bytes` / :func:`read_input_text` or checked by :func:`check_input_file` first:
it must be a regular file (a FIFO would block the read forever, ``/dev/zero`` would fill the memory) of at
most the size cap of its kind (:data:`MAX_TEXT_BYTES`, :data:`MAX_FRAME_BYTES`,
:data:`MAX_CHECKPOINT_BYTES`); anything else is a one-line error naming the file.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from .errors import DataFormatError, MissingDataError, quote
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


#: Largest text input (annotation, results, times, attribute flags, JSON index), bytes: 256 MiB.
MAX_TEXT_BYTES = 256 << 20
#: Largest frame file, bytes: 1 GiB (an 8000 x 8000 float TIFF is 768 MB).
MAX_FRAME_BYTES = 1 << 30
#: Largest checkpoint file, bytes: 16 GiB.
MAX_CHECKPOINT_BYTES = 16 << 30

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _size_text(n: int) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n} bytes"


def _check_stat(st: os.stat_result, path: str, what: str, max_bytes: int) -> None:
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a regular file")
        raise DataFormatError(f"{path}: {what} is {kind}, not a regular file")
    if st.st_size > max_bytes:
        raise DataFormatError(
            f"{path}: {what} is {_size_text(st.st_size)}, larger than the {_size_text(max_bytes)} limit"
        )


def check_input_file(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_TEXT_BYTES) -> Path:
    """Check that ``path`` (symbolic links followed) is a regular file of at most ``max_bytes``.

    For files handed to a library that opens them itself (checkpoints); :func:`read_input_bytes` checks
    and reads in one go.

    Raises:
        MissingDataError: nothing there.
        DataFormatError: a folder, FIFO, device or socket, or a file over the cap (names the file).
    """
    text = os.fspath(path)
    try:
        st = os.stat(text)
    except FileNotFoundError:
        raise MissingDataError(f"{text}: {what} not found") from None
    _check_stat(st, text, what, max_bytes)
    return Path(text)


def read_input_bytes(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of an input file, after checking it is a regular file of at most ``max_bytes``.

    The path is checked (:func:`check_input_file`), then opened without blocking (a FIFO swapped in
    meanwhile is refused, not waited on) and checked again on the open descriptor; at most ``max_bytes``
    are ever read.

    Raises:
        MissingDataError: nothing there.
        DataFormatError: not a regular file, or larger than ``max_bytes``.
        OSError: any other failure to open or read (permission denied, I/O error), with the path.
    """
    text = os.fspath(check_input_file(path, what, max_bytes))  # a device is never even opened
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(text, flags)
    except FileNotFoundError:
        raise MissingDataError(f"{text}: {what} not found") from None
    except IsADirectoryError:
        raise DataFormatError(f"{text}: {what} is a folder, not a regular file") from None
    try:
        _check_stat(os.fstat(fd), text, what, max_bytes)
        chunks, size = [], 0
        while size <= max_bytes:
            block = os.read(fd, min(1 << 24, max_bytes + 1 - size))
            if not block:
                break
            chunks.append(block)
            size += len(block)
        if size > max_bytes:  # grew while being read
            raise DataFormatError(f"{text}: {what} is larger than the {_size_text(max_bytes)} limit")
        return b"".join(chunks)
    except OSError as exc:
        _name_path(exc, Path(text))
        raise
    finally:
        os.close(fd)


def read_input_text(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_TEXT_BYTES) -> str:
    """:func:`read_input_bytes` decoded as UTF-8 (a byte-order mark dropped); not UTF-8 is an error."""
    data = read_input_bytes(path, what, max_bytes)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        bad = quote(data[exc.start : exc.start + 4])
        where = f"{os.fspath(path)}: {what}"
        raise DataFormatError(f"{where} is not UTF-8 text (byte {exc.start}: {bad})") from None


#: Extensions read as frames.
IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


#: Float frames: values within this of [0, 1] are read as 0-1, else within this of [0, 255] as 0-255.
FLOAT_TOLERANCE = 1e-3


def to_bgr_uint8(image: np.ndarray, source: str = "image") -> np.ndarray:
    """Convert what OpenCV may return into H x W x 3 uint8 BGR, logging each conversion.

    Grayscale (H x W or H x W x 1) is replicated, BGRA drops alpha, 16-bit is scaled by its full range
    (x / 257: 65535 -> 255). Float pixels are scaled by their range: a frame whose values all lie in
    [0, 1] is read as 0-1 (x 255), one within [0, 255] as 0-255 (rounded), anything else (negative,
    above 255, NaN or infinite) is refused. Other pixel types raise :class:`DataFormatError`.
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
    elif image.dtype in (np.float16, np.float32, np.float64):
        image = _float_to_uint8(image, source)
    elif image.dtype != np.uint8:
        raise DataFormatError(
            f"{source}: unsupported pixel type {image.dtype} (expected uint8, uint16 or float)"
        )
    return np.ascontiguousarray(image)


def _float_to_uint8(image: np.ndarray, source: str) -> np.ndarray:
    if not np.isfinite(image).all():
        raise DataFormatError(f"{source}: NaN or infinite pixel values")
    lo, hi = float(image.min()), float(image.max())
    if lo < -FLOAT_TOLERANCE or hi > 255.0 + FLOAT_TOLERANCE:
        raise DataFormatError(
            f"{source}: float pixels in [{lo:.4g}, {hi:.4g}], neither 0-1 nor 0-255; convert the frame to "
            "8-bit (or scale it to 0-1)"
        )
    scale = 255.0 if hi <= 1.0 + FLOAT_TOLERANCE else 1.0
    log.info("%s: float pixels in [%.4g, %.4g] read as 0-%s", source, lo, hi, "1" if scale > 1 else "255")
    return (np.clip(image.astype(np.float64) * scale, 0.0, 255.0) + 0.5).astype(np.uint8)


#: JPEG markers: start of scan, end of image.
_JPEG_SOS, _JPEG_EOI = b"\xff\xda", b"\xff\xd9"
_PNG_MAGIC, _PNG_IEND = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"


def truncation(data: bytes) -> str | None:
    """Why the bytes of a JPEG or PNG file are cut short (``None``: complete, or another format).

    A JPEG must end its last scan with an end-of-image marker (entropy-coded data never holds one, and
    one inside an EXIF thumbnail comes before the main scan); a PNG must hold its ``IEND`` chunk.
    """
    if data[:3] == b"\xff\xd8\xff":
        sos = data.rfind(_JPEG_SOS)
        if sos < 0 or data.find(_JPEG_EOI, sos) < 0:
            return f"truncated JPEG: no end-of-image marker ({len(data)} bytes)"
    elif data[:8] == _PNG_MAGIC and data.rfind(_PNG_IEND) < 0:
        return f"truncated PNG: no IEND chunk ({len(data)} bytes)"
    return None


#: How frames are decoded: any depth (16-bit, float kept for :func:`to_bgr_uint8`), any colour (grey kept,
#: alpha dropped), EXIF orientation applied, as ``cv2.imread``'s default does (IMREAD_UNCHANGED does not).
IMREAD_FLAGS = 2 | 4  # cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR


def read_image(path: str | os.PathLike, lenient: bool = False) -> np.ndarray:
    """Read a frame as H x W x 3 uint8 BGR, as ``cv2.imread`` gives it, strictly, converting odd formats.

    The file must be a regular file of at most :data:`MAX_FRAME_BYTES` (:func:`read_input_bytes`). EXIF
    orientation is applied as ``cv2.imread`` applies it; 16-bit and float frames are scaled by their
    range (:func:`to_bgr_uint8`). A JPEG or PNG cut short (:func:`truncation`) is an error naming the
    file, where OpenCV would print a nameless "Premature end of JPEG file" and return a grey lower part.

    Args:
        path: the frame file.
        lenient: decode a truncated frame with a warning naming the file instead (``--skip-bad``).

    Raises:
        MissingDataError: the file does not exist.
        DataFormatError: not a regular file, truncated (unless ``lenient``), or not decodable.
    """
    import cv2

    path = os.fspath(path)
    data = read_input_bytes(path, "frame", MAX_FRAME_BYTES)
    cut = truncation(data)
    if cut and not lenient:
        raise DataFormatError(f"{path}: {cut}; replace the frame (or pass --skip-bad to read what it holds)")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), IMREAD_FLAGS) if data else None
    if image is None and cut:  # some decoders refuse a cut buffer that the file reader decodes in part
        image = cv2.imread(path, IMREAD_FLAGS)
    if image is None:
        why = cut or "not a format OpenCV can decode"
        raise DataFormatError(f"{path}: unreadable image ({why})")
    if cut:
        log.warning("%s: %s; decoded what it holds", path, cut)
    return to_bgr_uint8(image, path)


def read_image_lenient(path: str | os.PathLike) -> np.ndarray:
    """:func:`read_image` with ``lenient=True`` (a picklable frame loader for ``--skip-bad``)."""
    return read_image(path, lenient=True)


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
