"""``nighttrack track SOURCE --init x,y,w,h``: track one target in a video, image folder, camera or stream.

Headless: the annotated frames (the box with the run's name and score, the fps; with
``--view enhanced`` the frame after the chain, for footage too dark to see; with ``--show-stages`` a
row of tiles filling the frame's width under it: the region the tracker looks at, raw and after each
stage, the predicted box in each) go to ``--out`` (a video file, or a folder of JPEGs). The box of every
frame goes to a text file (``x,y,w,h`` per line, pixels, 0-based; ``nan`` rows for frames that could
not be read): ``--boxes``, by default beside ``--out`` (``<out>_boxes.txt`` for a video, ``boxes.txt``
in a folder) or ``<results>/track/<source>_boxes.txt``, never into the source. A progress bar counts
the frames; a warning says once when the score stays under ``--low-score`` for ``--low-score-frames``
frames in a row. The end of the stream ends the run; an unreadable frame is skipped with a warning.
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

from .chain_options import add_chain_arguments, run_spec
from .run_options import THREADS

HELP = "track one target in a video file, image folder, camera index or stream URL"
DESCRIPTION = __doc__.split("\n\n")[0] if __doc__ else HELP

log = logging.getLogger(__name__)

#: Box colour (BGR) in the annotated frames and the stage tiles.
BOX_COLOUR = (0, 255, 0)
#: Longer side (px) at which ``--view enhanced`` runs the chain over the whole frame (display only).
VIEW_SIZE = 960
#: The stage strip is at most this share of the frame's height (tiles fill the width up to it).
STRIP_HEIGHT_SHARE = 2 / 3
#: Defaults of the low-score warning: a score under LOW_SCORE for LOW_SCORE_FRAMES frames in a row. On
#: the real night sequence person11 a CSRT that follows the person scores 0.12-0.35 after frame 20 (its
#: appearance score against the first frame), a KCF that lost him 0.00-0.05 for over 100 frames; with
#: DCE++ CSRT dipped under 0.1 for 30 frames once while still on him: the warning is a hint.
LOW_SCORE = 0.1
LOW_SCORE_FRAMES = 30


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .run_options import INIT_HELP

    parser.add_argument("source", help="video file, image folder, camera index (0) or stream URL")
    parser.add_argument("--init", required=True, help=INIT_HELP)
    add_chain_arguments(parser)
    parser.add_argument(
        "--out", type=Path, default=None, help="annotated output: a .mp4/.avi file or a folder"
    )
    parser.add_argument(
        "--boxes",
        type=Path,
        default=None,
        help="box file (default: beside --out, else <results>/track/<source>_boxes.txt)",
    )
    parser.add_argument(
        "--results", type=Path, default=Path("results"), help="results folder (default ./results)"
    )
    parser.add_argument(
        "--show-stages",
        action="store_true",
        help="under each frame, one row of tiles: the region the tracker looks at, raw and after each stage",
    )
    parser.add_argument(
        "--view",
        choices=("raw", "enhanced"),
        default="raw",
        help="main view: the frame as read (default) or after the chain (display only; the tracker is "
        f"unchanged; the chain runs at {VIEW_SIZE} px on the longer side)",
    )
    parser.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate of the output video (default 30)")
    parser.add_argument(
        "--threads", type=int, default=THREADS, help=f"torch and OpenCV threads (default {THREADS})"
    )
    parser.add_argument(
        "--low-score",
        type=float,
        default=LOW_SCORE,
        help=f"warn once when the score stays under this (default {LOW_SCORE}) ...",
    )
    parser.add_argument(
        "--low-score-frames",
        type=int,
        default=LOW_SCORE_FRAMES,
        help=f"... for this many frames in a row (default {LOW_SCORE_FRAMES}; 0: never warn)",
    )
    parser.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=True, help="progress bar (default on)"
    )


@dataclass
class LowScoreWatch:
    """Says once when the score stays under ``threshold`` for ``frames`` frames in a row.

    Attributes:
        threshold: the score under which a frame counts as low.
        frames: consecutive low frames that trigger the message (0: never).
    """

    threshold: float = LOW_SCORE
    frames: int = LOW_SCORE_FRAMES
    run: int = 0
    warned: bool = False

    def update(self, index: int, score: float, name: str = "tracker") -> str | None:
        """Count frame ``index``'s score; the warning text the first time the run is long enough."""
        self.run = self.run + 1 if score < self.threshold else 0
        if self.warned or self.frames <= 0 or self.run < self.frames:
            return None
        self.warned = True
        return (
            f"{name}: score under {self.threshold:.2f} for {self.run} frames in a row (frames "
            f"{index - self.run + 1}-{index}): the target is probably lost; try another --tracker, "
            "--enhancer dce, or a new --init"
        )


def default_boxes_path(out: Path | None, results: Path, label: str) -> Path:
    """Where the boxes go without ``--boxes``: beside the annotated video (``<stem>_boxes.txt``), inside
    the annotated folder (``boxes.txt``), else ``<results>/track/<label>_boxes.txt``."""
    if out is not None:
        if AnnotatedWriter.video_suffix(out):
            return out.with_name(f"{out.stem}_boxes.txt")
        return out / "boxes.txt"
    return results / "track" / f"{label}_boxes.txt"


def stage_strip(frame, box, chain, tracker=None, width=None, max_height=None, layout=None):
    """The region the tracker looks at around ``box``, raw and after each search stage of ``chain``: one
    row of labelled tiles ``width`` px wide (default the frame's), at most ``max_height`` tall (default
    :data:`STRIP_HEIGHT_SHARE` of the frame's height), the box drawn in each (BGR uint8, see
    :func:`nighttrack.stage_tiles.fill_strip`). The stages run on this region again (the tracker's own
    tensors are not kept). ``layout``: a dict kept over a run; the first call stores the tile size in it
    and later calls reuse it, so every annotated frame of a video has the same size (a frame-level
    tracker's window changes shape with the box)."""
    from nighttrack.stage_tiles import fill_strip, stage_crops, tile_size, tracker_region

    crop, (ox, oy, scale) = tracker_region(frame, box, tracker)
    crops = stage_crops(crop, chain)
    in_crop = None
    if box is not None:
        x, y, w, h = (float(v) for v in box)
        in_crop = ((x - ox) * scale, (y - oy) * scale, w * scale, h * scale)
    height, fwidth = frame.shape[:2]
    width, limit = width or fwidth, max_height or round(height * STRIP_HEIGHT_SHARE)
    layout = {} if layout is None else layout
    tile = layout.setdefault("tile", tile_size(crop.shape, len(crops), width, limit))
    return fill_strip(crops, width, limit, in_crop, BOX_COLOUR, tile=tile)


def enhanced_view(frame, chain, device="cpu", size: int = VIEW_SIZE):
    """The whole frame after the chain's search stages, run at ``size`` px on the longer side and
    resized back (for display; H x W x 3 uint8 BGR). The frame itself without a chain."""
    if chain is None or chain.empty:
        return frame
    from nighttrack.crop import process_region

    height, width = frame.shape[:2]
    longer = min(size, max(height, width))
    return process_region(
        frame, (0, 0, width, height), longer, lambda img: chain.run_image(img, "search", device)
    )


def annotate(frame, box, score: float, fps: float, strip=None, name: str | None = None):
    """Draw the box with ``name`` and the score above it, and the fps; with ``strip``, put it under the
    frame, the frame kept at its size (the canvas widens when the strip is wider). Line and text sizes
    follow the frame's size. Returns a new image (BGR uint8)."""
    import cv2
    import numpy as np

    from nighttrack.stage_tiles import place_under

    out = frame.copy()
    height = out.shape[0]
    thick = max(2, height // 360)
    font = max(0.5, height / 1200)
    if box is not None and all(np.isfinite(box)):
        x, y, w, h = (int(round(v)) for v in box)
        cv2.rectangle(out, (x, y), (x + w, y + h), BOX_COLOUR, thick, cv2.LINE_AA)
        text = f"{name} {score:.2f}" if name else f"{score:.2f}"
        (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, font, thick)
        ty = y - base - thick if y - th - base - thick > 0 else y + h + th + thick
        cv2.rectangle(out, (x, ty - th - base // 2), (x + tw + 4, ty + base), (0, 0, 0), -1)
        cv2.putText(out, text, (x + 2, ty), cv2.FONT_HERSHEY_SIMPLEX, font, BOX_COLOUR, thick, cv2.LINE_AA)
    cv2.putText(
        out, f"{fps:5.1f} fps  score {score:.2f}", (8, height - 10), cv2.FONT_HERSHEY_SIMPLEX, font,
        (0, 255, 255), max(1, thick // 2), cv2.LINE_AA,
    )  # fmt: skip
    return out if strip is None else place_under(out, strip)


class AnnotatedWriter:
    """Writes annotated frames to a video file (atomically: a temporary file renamed at the end) or as
    JPEGs into a folder."""

    SUFFIXES = (".mp4", ".avi", ".mkv", ".mov")

    def __init__(self, out: Path, fps: float):
        self.out, self.fps = out, fps
        self.is_video = self.video_suffix(out)
        self.tmp = out.with_name(f".{out.stem}.tmp{out.suffix}") if self.is_video else None
        self.writer = None
        self.count = 0

    @classmethod
    def video_suffix(cls, out: Path) -> bool:
        """True when ``out`` names a video file (by its suffix), False for a folder of JPEGs."""
        return out.suffix.lower() in cls.SUFFIXES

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
    from tqdm import tqdm

    from nighttrack.checks import check_box
    from nighttrack.errors import InputContractError
    from nighttrack.executors import set_threads
    from nighttrack.io import atomic_write_text

    from .frame_sources import count_frames, open_source, parse_init, source_label

    if args.max_frames is not None and args.max_frames < 1:
        raise InputContractError(f"--max-frames: expected an integer >= 1, got {args.max_frames}")
    if not (math.isfinite(args.fps) and args.fps > 0):
        raise InputContractError(f"--fps: expected a frame rate > 0 (frames per second), got {args.fps:g}")
    set_threads(max(1, args.threads))
    init_box = parse_init(args.init)
    if args.out is not None and Path(args.source).exists():
        from nighttrack.paths import check_not_input

        check_not_input(args.source, args.out, "--out")
    spec = run_spec(args)
    tracker = spec.build_tracker()
    name = spec.resolved().run_name
    chain = getattr(tracker, "preprocess", None)
    if chain is None and (args.show_stages or args.view == "enhanced") and spec.has_stages:
        chain = spec.build_chain()  # a tracker that ignores the chain (identity): show the stages anyway
    frames = open_source(args.source)
    total = count_frames(args.source)
    if args.max_frames is not None:
        total = args.max_frames if total is None else min(total, args.max_frames)
    boxes_path = args.boxes or default_boxes_path(args.out, args.results, source_label(args.source))
    writer = AnnotatedWriter(args.out, args.fps) if args.out else None
    watch = LowScoreWatch(args.low_score, args.low_score_frames)
    layout: dict = {}  # the stage strip's tile size, fixed by the first frame
    rows: list[tuple[float, float, float, float]] = []
    box, score, fps, started = None, 1.0, 0.0, False
    seconds, tracked, unreadable = 0.0, 0, 0
    ok = False
    bar = tqdm(total=total, unit="frame", desc=name, disable=not args.progress, mininterval=1.0)
    try:
        for index, frame, _label in frames:
            if args.max_frames is not None and index >= args.max_frames:
                break
            bar.update(1)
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
                message = watch.update(index, score, name)
                if message:
                    log.warning(message)
            dt = time.perf_counter() - tic
            seconds += dt
            tracked += 1
            fps = tracked / seconds if seconds > 0 else 0.0
            bar.set_postfix_str(f"{fps:.1f} fps, score {score:.2f}", refresh=False)
            rows.append(box)
            if writer is not None:
                view = enhanced_view(frame, chain, spec.device) if args.view == "enhanced" else frame
                strip = stage_strip(frame, box, chain, tracker, layout=layout) if args.show_stages else None
                writer.write(annotate(view, box, score, fps, strip, name))
        ok = True
    finally:
        bar.close()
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
