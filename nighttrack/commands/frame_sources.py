"""Frame sources for ``nighttrack track``: a video file, an image folder, a camera index or a stream URL.

Each source yields ``(index, frame_or_None, label)``: the frame as H x W x 3 uint8 BGR, or ``None`` when
that frame could not be read (an unreadable image file, a dropped stream frame); the label names the
file or the frame for messages. The iteration ends at the end of the stream. Nothing here downloads;
stream URLs are opened with OpenCV's open and read timeouts so an unreachable address never hangs.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError

log = logging.getLogger(__name__)

#: OpenCV open/read timeout for streams and cameras (ms).
STREAM_TIMEOUT_MS = 5000
#: Consecutive failed reads after which a stream or camera is taken to have ended.
STREAM_MAX_FAILURES = 25

Frame = tuple[int, "np.ndarray | None", str]


def source_kind(source: str) -> str:
    """``folder``, ``video``, ``camera`` (an integer index) or ``stream`` (a URL)."""
    if "://" in source:
        return "stream"
    if source.isdigit():
        return "camera"
    path = Path(source).expanduser()
    if path.is_dir():
        return "folder"
    if path.is_file():
        return "video"
    if path.exists():  # a FIFO or a device: OpenCV would block on it or read forever
        from nighttrack.io import check_input_file

        check_input_file(path, "video source")
    raise MissingDataError(f"{source}: no such video file, image folder, camera index or stream URL")


def source_label(source: str) -> str:
    """A file-name-safe short name of the source (for default output names)."""
    kind = source_kind(source)
    if kind == "camera":
        return f"camera{source}"
    if kind == "stream":
        return "stream"
    return (
        Path(source).expanduser().resolve().name.rsplit(".", 1)[0] if kind == "video" else Path(source).name
    )


def _folder_frames(folder: Path) -> Iterator[Frame]:
    from nighttrack.io import IMAGE_EXTENSIONS, read_image

    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
    if not files:
        raise MissingDataError(f"{folder}: no images ({', '.join(IMAGE_EXTENSIONS)})")
    for i, path in enumerate(files):
        try:
            yield i, read_image(path), str(path)
        except (DataFormatError, MissingDataError) as exc:
            log.warning("%s; frame %d skipped", exc, i)
            yield i, None, str(path)


def _capture_frames(source: str, kind: str) -> Iterator[Frame]:
    import cv2

    from nighttrack.io import to_bgr_uint8

    if kind == "camera":
        cap = cv2.VideoCapture(int(source))
    elif kind == "stream":
        params = [
            cv2.CAP_PROP_OPEN_TIMEOUT_MSEC,
            STREAM_TIMEOUT_MS,
            cv2.CAP_PROP_READ_TIMEOUT_MSEC,
            STREAM_TIMEOUT_MS,
        ]
        cap = cv2.VideoCapture(source, cv2.CAP_FFMPEG, params)
    else:
        cap = cv2.VideoCapture(str(Path(source).expanduser()))
    if not cap.isOpened():
        raise DataFormatError(f"{source}: OpenCV cannot open this {kind}")
    total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if kind == "video" else 0
    index, failures = 0, 0
    try:
        while True:
            ok, frame = cap.read()
            if ok and frame is not None:
                failures = 0
                try:
                    frame = to_bgr_uint8(frame, f"{source} frame {index}")
                except DataFormatError as exc:
                    log.warning("%s; frame skipped", exc)
                    frame = None
                yield index, frame, f"{source} frame {index}"
                index += 1
                continue
            # a failed read: the end of a file, or a bad or dropped frame
            if kind == "video" and (total <= 0 or index >= total):
                return
            failures += 1
            if failures >= STREAM_MAX_FAILURES:
                if kind == "video":
                    log.warning(
                        "%s: %d frames unreadable in a row; stopping at frame %d", source, failures, index
                    )
                return
            log.warning("%s: frame %d unreadable; skipped", source, index)
            yield index, None, f"{source} frame {index}"
            index += 1
    finally:
        cap.release()


def count_frames(source: str | os.PathLike) -> int | None:
    """How many frames ``source`` has: the images of a folder, a video's frame count (as its header
    says); ``None`` for a camera, a stream or a video that does not say (for progress bars)."""
    source = os.fspath(source)
    kind = source_kind(source)
    if kind == "folder":
        from nighttrack.io import IMAGE_EXTENSIONS

        return sum(1 for p in Path(source).expanduser().iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
    if kind != "video":
        return None
    import cv2

    cap = cv2.VideoCapture(str(Path(source).expanduser()))
    try:
        total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0
    finally:
        cap.release()
    return total if total > 0 else None


def open_source(source: str | os.PathLike) -> Iterator[Frame]:
    """Iterate over the frames of ``source`` (see the module docstring)."""
    source = os.fspath(source)
    kind = source_kind(source)
    if kind == "folder":
        return _folder_frames(Path(source).expanduser())
    return _capture_frames(source, kind)


def parse_init(value: str) -> tuple[float, float, float, float]:
    """``--init``: ``x,y,w,h`` (pixels, 0-based) or an annotation file whose first row is used.

    Raises:
        InputContractError: neither four numbers nor an existing file.
        DataFormatError: the file's first line does not parse (names the file and line).
    """
    text = value.strip()
    parts = text.replace(",", " ").split()
    if len(parts) == 4:
        try:
            x, y, w, h = (float(p) for p in parts)
            return (x, y, w, h)
        except ValueError:
            pass
    path = Path(text).expanduser()
    if path.is_file():
        from nighttrack.benchmarks import read_box_file

        boxes = read_box_file(path, what="initial box")
        if len(boxes) == 0 or not np.isfinite(boxes[0]).all():
            raise DataFormatError(f"{path}: line 1: the first box must be four finite numbers")
        x, y, w, h = (float(v) for v in boxes[0])
        return (x, y, w, h)
    raise InputContractError(f"--init: expected x,y,w,h or an annotation file, got {value!r}")
