"""``nighttrack figure strip SOURCE --init x,y,w,h``: each tracker's box on a strip of frames of one
sequence without annotations (real night footage, say), one strip per chain.

Every tracker of ``--trackers`` runs with every chain of ``--chains`` over the frames of ``SOURCE`` (an
image folder or a video file, read as ``nighttrack track`` reads it; the first ``--max-frames``) from
the initial box, in the OPE frame loop (:func:`nighttrack.loop.run_sequence`; the random generators
seeded from the source's name, so a run gives the same boxes whatever the order). Into the folder
``--out`` (created; never the source nor a folder inside it; nothing else is written) go:

* ``strip_<chain>.jpg``: every ``--every``-th frame and the last, the whole frame scaled to ``--width``
  px and brightened with a display gamma (for viewing only: the trackers read the frames as they are),
  four to a row, each tracker's box in its colour, a legend above;
* ``boxes_<tracker>_<chain>.txt``: that run's boxes, ``x,y,w,h`` per frame (pixels, 0-based; frame 0
  is the initial box).

It prints the CPU and each run's mean wall time per frame (the ``init`` and ``track`` calls; frame
reading not included): one pass on a possibly busy machine, not a benchmark (``nighttrack bench``
gives ratios).
A chain is ``raw``, an enhancer (``dce``), a denoiser (``cgd``) or ``ENHANCER+DENOISER`` (``dce+cgd``).

Example (a real night sequence of a walking person, 1080p)::

    nighttrack figure strip ../shared/real-night/person11 --init 1045,515,105,375 \\
        --out /tmp/person11-strips --trackers csrt kcf mosse siamrpnpp --chains raw dce dce+cgd
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from nighttrack.errors import DataFormatError, InputContractError, UnknownNameError

if TYPE_CHECKING:
    import numpy as np

#: Box colours (BGR), one per tracker in ``--trackers`` order (the first is ``track``'s box colour).
COLOURS = ((0, 255, 0), (0, 200, 255), (255, 120, 0), (255, 0, 255), (0, 0, 255), (255, 255, 0))
#: Display gamma of the dark frames in the strip (viewing only; the trackers read the frames as they are).
DISPLAY_GAMMA = 0.45
#: Frames per row of the strip.
COLUMNS = 4
#: Defaults of the options (the ones of the example above).
TRACKERS = ("csrt", "kcf", "mosse", "siamrpnpp")
CHAINS = ("raw", "dce", "dce+cgd")
EVERY = 26
WIDTH = 480
#: Narrowest frame in the strip (px): the frame label must fit.
MIN_WIDTH = 64


def _names(values: Sequence[str]) -> list[str]:
    """``--trackers csrt kcf`` and ``--trackers csrt,kcf`` alike: the names in order, each once."""
    out: list[str] = []
    for value in values:
        for name in value.split(","):
            if name.strip() and name.strip() not in out:
                out.append(name.strip())
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .run_options import INIT_HELP, THREADS

    parser.add_argument("source", help="image folder or video file (one sequence)")
    parser.add_argument("--init", required=True, help=INIT_HELP)
    parser.add_argument("--out", type=Path, required=True, help="output folder (created)")
    parser.add_argument(
        "--trackers", nargs="+", default=list(TRACKERS), metavar="NAME",
        help=f"trackers, in legend order (space- or comma-separated; default {' '.join(TRACKERS)})",
    )  # fmt: skip
    parser.add_argument(
        "--chains", nargs="+", default=list(CHAINS), metavar="CHAIN",
        help=f"raw, ENHANCER, DENOISER or ENHANCER+DENOISER, one strip each (default {' '.join(CHAINS)})",
    )  # fmt: skip
    parser.add_argument("--every", type=int, default=EVERY, help=f"frame step of the strip (default {EVERY})")
    parser.add_argument(
        "--width", type=int, default=WIDTH, help=f"width of each frame in the strip (px, default {WIDTH})"
    )
    parser.add_argument("--max-frames", type=int, default=None, help="only the first N frames")
    parser.add_argument(
        "--threads", type=int, default=THREADS, help=f"torch and OpenCV threads (default {THREADS})"
    )


def chain_parts(chain: str) -> tuple[str, str]:
    """``(enhancer, denoiser)`` of a chain: ``raw`` -> (none, none), ``dce`` -> (dce, none), ``cgd`` ->
    (none, cgd), ``dce+cgd`` -> (dce, cgd). Unknown names are one-line errors naming ``--chains``."""
    from .names import plugin_names

    enhancers, denoisers = set(plugin_names("enhancer")), set(plugin_names("denoiser"))
    stages = [p for p in chain.split("+") if p and p not in ("raw", "none")]
    if not stages:
        return "none", "none"
    denoiser = stages.pop() if stages[-1] in denoisers else "none"
    if len(stages) > 1:
        raise InputContractError(
            f"--chains {chain!r}: expected raw, ENHANCER, DENOISER or ENHANCER+DENOISER (e.g. dce+cgd)"
        )
    enhancer = stages[0] if stages else "none"
    if enhancer not in enhancers:
        raise UnknownNameError("enhancer or denoiser (--chains)", enhancer, enhancers | denoisers)
    return enhancer, denoiser


def display_lut(gamma: float = DISPLAY_GAMMA) -> np.ndarray:
    """The 256-entry uint8 lookup table ``255 * (v / 255) ** gamma`` (gamma < 1 brightens)."""
    import numpy as np

    return np.clip(((np.arange(256) / 255.0) ** gamma) * 255 + 0.5, 0, 255).astype(np.uint8)


def strip_picks(n: int, every: int) -> list[int]:
    """Indices of the frames in the strip: every ``every``-th of ``n`` from 0, and the last."""
    picks = list(range(0, n, every))
    if picks[-1] != n - 1:
        picks.append(n - 1)
    return picks


def draw_strip(
    frames: Sequence[np.ndarray], runs: Mapping[str, np.ndarray], every: int, width: int
) -> np.ndarray:
    """The strip: :func:`strip_picks` frames (H x W x 3 uint8 BGR) scaled to ``width`` px, brightened
    (:func:`display_lut`), each run's boxes (N x 4, x, y, w, h px) drawn in its colour, labelled
    ``frame <1-based index>``, :data:`COLUMNS` to a row, the legend (run names in their colours) above."""
    import cv2
    import numpy as np

    lut = display_lut()
    scale = width / frames[0].shape[1]
    tiles = []
    for i in strip_picks(len(frames), every):
        tile = cv2.resize(cv2.LUT(frames[i], lut), None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        for k, boxes in enumerate(runs.values()):
            x, y, w, h = (v * scale for v in boxes[i])
            colour = COLOURS[k % len(COLOURS)]
            cv2.rectangle(tile, (round(x), round(y)), (round(x + w), round(y + h)), colour, 2)
        cv2.putText(
            tile, f"frame {i + 1}", (6, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA
        )
        tiles.append(tile)
    rows = [tiles[r : r + COLUMNS] for r in range(0, len(tiles), COLUMNS)]
    blank = np.zeros_like(tiles[0])
    grid = np.concatenate([np.concatenate(r + [blank] * (COLUMNS - len(r)), axis=1) for r in rows], axis=0)
    legend = np.zeros((34, grid.shape[1], 3), np.uint8)
    x = 8
    for k, name in enumerate(runs):
        colour = COLOURS[k % len(COLOURS)]
        cv2.putText(legend, name, (x, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, colour, 2, cv2.LINE_AA)
        x += 24 + cv2.getTextSize(name, cv2.FONT_HERSHEY_SIMPLEX, 0.7, 2)[0][0]
    return np.concatenate([legend, grid], axis=0)


def read_frames(source: str, max_frames: int | None) -> list[np.ndarray]:
    """The first ``max_frames`` frames of an image folder or a video file (H x W x 3 uint8 BGR)."""
    from .frame_sources import open_source, source_kind

    kind = source_kind(source)
    if kind not in ("folder", "video"):
        raise InputContractError(
            f"{source}: figure strip reads an image folder or a video file, not a {kind}"
        )
    frames = []
    for index, frame, label in open_source(source):
        if max_frames is not None and index >= max_frames:
            break
        if frame is None:
            raise DataFormatError(f"{label}: frame {index} cannot be read (the strip needs every frame)")
        frames.append(frame)
    if not frames:
        raise DataFormatError(f"{source}: no frames")
    return frames


def run(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from nighttrack.checks import check_box
    from nighttrack.executors import set_threads
    from nighttrack.inference import seed_everything
    from nighttrack.io import atomic_write_bytes, atomic_write_text
    from nighttrack.loop import run_sequence, sequence_seed
    from nighttrack.paths import check_name, check_not_input
    from nighttrack.pipeline import RunSpec
    from nighttrack.precision import cpu_info
    from nighttrack.types import TrackSequence

    from .frame_sources import parse_init, source_label
    from .names import plugin_names

    least_values = (
        ("--every", args.every, 1),
        ("--width", args.width, MIN_WIDTH),
        ("--max-frames", args.max_frames, 1),
        ("--threads", args.threads, 1),
    )
    for option, value, least in least_values:
        if value is not None and value < least:
            raise InputContractError(f"{option}: expected an integer >= {least}, got {value}")
    trackers, chains = _names(args.trackers), _names(args.chains)
    known = plugin_names("tracker")
    for tracker in trackers:
        if tracker not in known:
            raise UnknownNameError("tracker (--trackers)", tracker, known)
    parts = {chain: chain_parts(chain) for chain in chains}
    for tracker in trackers:
        for chain in chains:
            check_name(f"boxes_{tracker}_{chain}.txt", "--trackers / --chains file name")
    check_not_input(args.source, args.out, "--out")
    set_threads(args.threads)
    init = parse_init(args.init)
    frames = read_frames(args.source, args.max_frames)
    init = check_box(init, frames[0].shape, name="--init")
    name = source_label(args.source)
    print(cpu_info().header())  # the per-frame times below read beside it
    paths = [Path(f"{i:06d}") for i in range(len(frames))]  # keys of the frames held in memory
    sequence = TrackSequence(
        name=name,
        frames=paths,
        groundtruth=np.array([init] + [[np.nan] * 4] * (len(frames) - 1), dtype=np.float64),
        loader=lambda path: frames[int(path.name)],
    )
    for chain in chains:
        enhancer, denoiser = parts[chain]
        runs: dict[str, np.ndarray] = {}
        for tracker_name in trackers:
            tracker = RunSpec(tracker=tracker_name, enhancer=enhancer, denoiser=denoiser).build_tracker()
            seed_everything(sequence_seed(name))
            boxes, times = run_sequence(tracker, sequence)
            runs[tracker_name] = boxes
            text = "".join(",".join(f"{v:.2f}" for v in row) + "\n" for row in boxes)
            atomic_write_text(args.out / f"boxes_{tracker_name}_{chain}.txt", text)
            print(f"{tracker_name} {chain}: {len(frames)} frames, {1000 * times.mean():.1f} ms per frame")
        ok, data = cv2.imencode(".jpg", draw_strip(frames, runs, args.every, args.width))
        if not ok:
            raise DataFormatError(f"{args.out / f'strip_{chain}.jpg'}: OpenCV could not encode the strip")
        atomic_write_bytes(args.out / f"strip_{chain}.jpg", data.tobytes())
        print(f"wrote {args.out / f'strip_{chain}.jpg'}")
    return 0
