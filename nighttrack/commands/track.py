"""``nighttrack track SOURCE --init x,y,w,h``: track one target in a video, image folder, camera or stream.

Headless: the annotated frames (box, score, fps, and with ``--show-stages`` one row of equal tiles of
the search crop, raw, enhanced and denoised) go to ``--out`` (a video file, or a folder of JPEGs);
the box of every frame goes to a text file (``x,y,w,h`` per line, pixels, 0-based; ``nan`` rows for
frames that could not be read). The end of the stream ends the run; an unreadable frame is skipped
with a warning.
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from pathlib import Path

from .chain_options import add_chain_arguments, run_spec

HELP = "track one target in a video file, image folder, camera index or stream URL"
DESCRIPTION = __doc__.split("\n\n")[0] if __doc__ else HELP

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", help="video file, image folder, camera index (0) or stream URL")
    parser.add_argument(
        "--init",
        required=True,
        help="initial box x,y,w,h (pixels, 0-based) or an annotation file (first row)",
    )
    add_chain_arguments(parser)
    parser.add_argument(
        "--out", type=Path, default=None, help="annotated output: a .mp4/.avi file or a folder"
    )
    parser.add_argument("--boxes", type=Path, default=None, help="box file (default <source>_boxes.txt)")
    parser.add_argument(
        "--show-stages",
        action="store_true",
        help="under each frame, one row of equal tiles: the search crop raw and after each stage",
    )
    parser.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate of the output video (default 30)")
    parser.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")


def stage_strip(frame, box, chain, tracker=None, frame_shape=None):
    """The tracker's search crop around ``box``, raw and after each search stage of ``chain``: one row of
    equal-size labelled tiles (BGR uint8, see :mod:`nighttrack.stage_tiles`), sized for a frame of
    ``frame_shape`` (default ``frame.shape``): at most the crop's own size, the frame's width and half
    its height. The stages run on this crop again (the tracker's own tensors are not kept)."""
    from nighttrack.stage_tiles import compose_strip, stage_tiles, strip_tile_side

    crops = stage_tiles(frame, box, chain, tracker)
    height, width = (frame_shape or frame.shape)[:2]
    side = strip_tile_side(width, height, len(crops), native=crops[0][1].shape[0])
    return compose_strip(crops, side)


def annotate(frame, box, score: float, fps: float, strip=None):
    """Draw the box, the score and the fps; with ``strip``, put it under the frame, the frame kept at its
    size (the canvas widens when the strip is wider). Returns a new image (BGR uint8)."""
    import cv2
    import numpy as np

    from nighttrack.stage_tiles import place_under

    out = frame.copy()
    if box is not None and all(np.isfinite(box)):
        x, y, w, h = (int(round(v)) for v in box)
        cv2.rectangle(out, (x, y), (x + w, y + h), (0, 255, 0), 2)
    cv2.putText(
        out, f"{fps:5.1f} fps  score {score:.2f}", (8, out.shape[0] - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
        (0, 255, 255), 1, cv2.LINE_AA,
    )  # fmt: skip
    return out if strip is None else place_under(out, strip)


class AnnotatedWriter:
    """Writes annotated frames to a video file (atomically: a temporary file renamed at the end) or as
    JPEGs into a folder."""

    def __init__(self, out: Path, fps: float):
        self.out, self.fps = out, fps
        self.is_video = out.suffix.lower() in (".mp4", ".avi", ".mkv", ".mov")
        self.tmp = out.with_name(f".{out.stem}.tmp{out.suffix}") if self.is_video else None
        self.writer = None
        self.count = 0

    def write(self, frame) -> None:
        import cv2

        if self.is_video:
            if self.writer is None:
                self.out.parent.mkdir(parents=True, exist_ok=True)
                fourcc = cv2.VideoWriter_fourcc(*("mp4v" if self.out.suffix.lower() != ".avi" else "MJPG"))
                self.writer = cv2.VideoWriter(
                    str(self.tmp), fourcc, self.fps, (frame.shape[1], frame.shape[0])
                )
                if not self.writer.isOpened():
                    from nighttrack.errors import InputContractError

                    raise InputContractError(f"--out {self.out}: OpenCV cannot write this video format")
            self.writer.write(frame)
        else:
            from nighttrack.io import atomic_write_bytes

            ok, data = cv2.imencode(".jpg", frame)
            atomic_write_bytes(self.out / f"{self.count:06d}.jpg", data.tobytes())
        self.count += 1

    def close(self, keep: bool = True) -> None:
        import os

        if self.writer is not None:
            self.writer.release()
            if keep and self.count:
                os.replace(self.tmp, self.out)
            elif self.tmp.exists():
                self.tmp.unlink()


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.checks import check_box
    from nighttrack.errors import InputContractError
    from nighttrack.io import atomic_write_text

    from .frame_sources import open_source, parse_init, source_label

    if args.max_frames is not None and args.max_frames < 1:
        raise InputContractError(f"--max-frames: expected an integer >= 1, got {args.max_frames}")
    if not (math.isfinite(args.fps) and args.fps > 0):
        raise InputContractError(f"--fps: expected a frame rate > 0 (frames per second), got {args.fps:g}")
    torch.set_num_threads(max(1, args.threads))
    init_box = parse_init(args.init)
    if args.out is not None and Path(args.source).exists():
        from nighttrack.paths import check_not_input

        check_not_input(args.source, args.out, "--out")
    spec = run_spec(args)
    tracker = spec.build_tracker()
    chain = getattr(tracker, "preprocess", None)
    if chain is None and args.show_stages and spec.has_stages:
        chain = spec.build_chain()  # a tracker that ignores the chain (identity): show the stages anyway
    frames = open_source(args.source)
    boxes_path = args.boxes or Path(f"{source_label(args.source)}_boxes.txt")
    writer = AnnotatedWriter(args.out, args.fps) if args.out else None
    rows: list[tuple[float, float, float, float]] = []
    box, score, fps, started = None, 1.0, 0.0, False
    seconds, tracked, unreadable = 0.0, 0, 0
    ok = False
    try:
        for index, frame, _label in frames:
            if args.max_frames is not None and index >= args.max_frames:
                break
            if frame is None:
                unreadable += 1
                rows.append((math.nan,) * 4)
                continue
            tic = time.perf_counter()
            if not started:
                box = check_box(init_box, frame.shape, name="--init")
                tracker.init(frame, box)
                started = True
            else:
                result = tracker.track(frame)
                box, score = tuple(float(v) for v in result.box), float(result.score)
            dt = time.perf_counter() - tic
            seconds += dt
            tracked += 1
            fps = tracked / seconds if seconds > 0 else 0.0
            rows.append(box)
            if writer is not None:
                strip = stage_strip(frame, box, chain, tracker) if args.show_stages else None
                writer.write(annotate(frame, box, score, fps, strip))
        ok = True
    finally:
        if rows:
            text = "".join(",".join(repr(float(v)) for v in row) + "\n" for row in rows)
            atomic_write_text(boxes_path, text)
        if writer is not None:
            writer.close(keep=ok or writer.count > 0)
    if not started:
        from nighttrack.errors import MissingDataError

        raise MissingDataError(f"{args.source}: no readable frame to start on")
    print(
        f"tracked {tracked} frames at {fps:.1f} fps ({unreadable} unreadable skipped); "
        f"boxes: {boxes_path}" + (f"; annotated: {args.out}" if writer is not None else "")
    )
    return 0
