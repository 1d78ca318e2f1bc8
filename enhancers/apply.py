"""Apply an enhancer stage to whole frames, image files, folders and videos (``nighttrack enhance``)."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError
from nighttrack.io import IMAGE_EXTENSIONS, atomic_write_bytes, read_image
from nighttrack.paths import check_not_input
from nighttrack.precision import autocast
from nighttrack.stage import bgr_to_tensor, tensor_to_bgr

log = logging.getLogger(__name__)

VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")
#: FourCC per output video extension (OpenCV's built-in encoders).
FOURCC = {".avi": "MJPG", ".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".mkv": "MJPG", ".webm": "MJPG"}


def enhance_frame(stage: torch.nn.Module, frame: np.ndarray, precision: str = "auto") -> np.ndarray:
    """Run ``stage`` on one H x W x 3 uint8 BGR frame; returns the enhanced frame, same shape and type.

    ``precision``: one of :data:`nighttrack.precision.PRECISIONS`; ``auto`` (default) is bf16 only on
    CPUs with native bf16 units, fp32 elsewhere.
    """
    with torch.inference_mode(), autocast("cpu", precision):
        out = stage(bgr_to_tensor(frame))
    return tensor_to_bgr(out.float())


def write_image(path: str | os.PathLike, frame: np.ndarray) -> Path:
    """Encode by extension and write atomically."""
    import cv2

    path = Path(path)
    ok, buf = cv2.imencode(path.suffix or ".png", frame)
    if not ok:
        raise DataFormatError(f"{path}: OpenCV cannot write this image format")
    return atomic_write_bytes(path, buf.tobytes())


def iter_video(path: str | os.PathLike) -> Iterator[np.ndarray]:
    """Frames of a video as H x W x 3 uint8 BGR."""
    import cv2

    cap = cv2.VideoCapture(os.fspath(path))
    if not cap.isOpened():
        raise DataFormatError(f"{path}: unreadable video (not a format OpenCV can decode)")
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            yield frame
    finally:
        cap.release()


def enhance_video(stage: torch.nn.Module, src: Path, dst: Path, precision: str = "auto") -> int:
    """Enhance every frame of ``src`` into ``dst`` (written beside it, then renamed); returns frame count."""
    import cv2

    cap = cv2.VideoCapture(os.fspath(src))
    fps = cap.get(cv2.CAP_PROP_FPS) or 25.0
    cap.release()
    if dst.suffix.lower() not in FOURCC:
        raise InputContractError(f"{dst}: output video extension must be one of {', '.join(FOURCC)}")
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.stem}.tmp{dst.suffix}")
    writer = None
    count = 0
    try:
        for frame in iter_video(src):
            out = enhance_frame(stage, frame, precision)
            if writer is None:
                h, w = out.shape[:2]
                writer = cv2.VideoWriter(
                    os.fspath(tmp), cv2.VideoWriter_fourcc(*FOURCC[dst.suffix.lower()]), fps, (w, h)
                )
                if not writer.isOpened():
                    raise DataFormatError(f"{dst}: OpenCV cannot open a video writer for this format")
            writer.write(out)
            count += 1
        if writer is None:
            raise DataFormatError(f"{src}: the video has no frames")
        writer.release()
        writer = None
        os.replace(tmp, dst)
    finally:
        if writer is not None:
            writer.release()
        if tmp.exists():
            tmp.unlink()
    return count


def enhance_path(
    stage: torch.nn.Module, src: str | os.PathLike, dst: str | os.PathLike, precision: str = "auto"
) -> list[Path]:
    """Enhance an image file, every image of a folder (not recursive), or a video.

    ``dst`` is a file for an image (or a folder, then the input's name is kept) and a video; a folder for
    a folder input. Returns the files written.
    """
    src, dst = Path(src), Path(dst)
    if not src.exists():
        raise MissingDataError(f"{src}: input not found")
    check_not_input(src, dst)
    if src.is_dir():
        files = sorted(p for p in src.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
        if not files:
            raise MissingDataError(f"{src}: no images ({', '.join(IMAGE_EXTENSIONS)}) in this folder")
        return [write_image(dst / f.name, enhance_frame(stage, read_image(f), precision)) for f in files]
    if src.suffix.lower() in VIDEO_EXTENSIONS:
        n = enhance_video(stage, src, dst, precision)
        log.info("%s: %d frames enhanced", src, n)
        return [dst]
    if src.suffix.lower() not in IMAGE_EXTENSIONS:
        raise DataFormatError(
            f"{src}: not an image ({', '.join(IMAGE_EXTENSIONS)}) or video ({', '.join(VIDEO_EXTENSIONS)})"
        )
    target = dst / src.name if dst.is_dir() or not dst.suffix else dst
    check_not_input(src, target)
    return [write_image(target, enhance_frame(stage, read_image(src), precision))]
