"""Stage tiles: the tracker's search crop, raw and after each stage, as equal-size labelled tiles.

One set of functions feeds both ``nighttrack track --show-stages`` (a strip under the annotated frame)
and the thumbnail strips of the HTML report (:mod:`nighttrack.reports.html`):

* :func:`search_crop` cuts the crop the tracker takes around a box (pysot's search region: context 0.5,
  ``instance_size / exemplar_size`` times the template side, average-colour padding), at the tracker's
  input size (255 px for SiamRPN++ / SiamCAR);
* :func:`stage_crops` runs the chain's search stages on it, keeping every intermediate output, exactly
  as :class:`~nighttrack.chain.StageChain` does (BGR 0-255 -> RGB [0, 1] -> stages -> BGR);
* :func:`compose_strip` lays them out as one row of equal squares, each under a label bar;
* :func:`strip_tile_side` and :func:`place_under` keep the frame at its size and the strip no taller
  than half the frame.

Images are H x W x 3 uint8 **BGR**; boxes are (x, y, w, h) in pixels, 0-based.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .crop import context_size, get_subwindow, pad_colour

#: pysot's search geometry defaults (SiamRPN++ / SiamCAR): crop side in px, template side, context.
INSTANCE_SIZE = 255
EXEMPLAR_SIZE = 127
CONTEXT_AMOUNT = 0.5
#: Height of the label bar above each tile (px), gap between tiles (px), smallest tile side (px).
LABEL_HEIGHT = 18
GAP = 2
MIN_TILE = 64
#: Colours (BGR): background of the strip and label bars, label text.
BACKGROUND = (32, 32, 32)
TEXT = (0, 255, 255)


def tracker_geometry(tracker: Any = None) -> tuple[int, int, float]:
    """``(instance_size, exemplar_size, context_amount)`` of ``tracker`` (its ``params``), else pysot's."""
    params = getattr(tracker, "params", None)
    return (
        int(getattr(params, "instance_size", INSTANCE_SIZE)),
        int(getattr(params, "exemplar_size", EXEMPLAR_SIZE)),
        float(getattr(params, "context_amount", CONTEXT_AMOUNT)),
    )


def search_crop(frame: np.ndarray, box: Sequence[float], tracker: Any = None) -> np.ndarray:
    """The search crop the tracker takes around ``box`` (S x S x 3 uint8 BGR, S = its instance size).

    The centre is pysot's ``x + (w - 1) / 2``; the window side is ``sqrt((w+p)(h+p)) * S / exemplar``
    with ``p = context * (w + h)``; outside the frame is the frame's average colour.
    """
    instance, exemplar, context = tracker_geometry(tracker)
    x, y, w, h = (float(v) for v in box)
    centre = (x + (w - 1) / 2, y + (h - 1) / 2)
    side = context_size(max(w, 1.0), max(h, 1.0), context) * instance / exemplar
    return get_subwindow(frame, centre, instance, max(1, round(side)), pad_colour(frame))


def stage_crops(crop: np.ndarray, chain: Any = None, kind: str = "search") -> list[tuple[str, np.ndarray]]:
    """``[("raw", crop), (stage name, output), ...]``: the crop after each stage of ``chain``'s
    ``kind`` stages, every image the crop's size (uint8 BGR). ``chain=None`` gives the raw crop only."""
    out = [("raw", crop)]
    if chain is None:
        return out
    import torch

    x = torch.from_numpy(np.ascontiguousarray(crop.transpose(2, 0, 1)))[None].float()
    for name, y in chain.intermediates(x, kind=kind):
        img = y[0].permute(1, 2, 0).cpu().numpy()
        out.append((name, np.ascontiguousarray(np.clip(img + 0.5, 0, 255).astype(np.uint8))))
    return out


def stage_tiles(frame: np.ndarray, box: Sequence[float], chain: Any = None, tracker: Any = None):
    """:func:`stage_crops` of :func:`search_crop`: the labelled crops of one frame."""
    return stage_crops(search_crop(frame, box, tracker), chain)


def strip_tile_side(frame_width: int, frame_height: int, tiles: int, native: int = INSTANCE_SIZE) -> int:
    """Tile side (px) for ``tiles`` tiles under a ``frame_width x frame_height`` frame.

    As large as the crop itself (``native``, never upscaled), the row no wider than the frame, the
    strip (label included) no taller than half the frame; at least :data:`MIN_TILE` (then the canvas
    is widened: see :func:`place_under`).
    """
    tiles = max(1, tiles)
    fit_width = (frame_width - GAP * (tiles - 1)) // tiles
    fit_height = frame_height // 2 - LABEL_HEIGHT
    return int(max(MIN_TILE, min(native, fit_width, fit_height)))


def label_tile(image: np.ndarray, label: str, side: int) -> np.ndarray:
    """``image`` resized to ``side x side`` under a :data:`LABEL_HEIGHT` bar holding ``label``."""
    import cv2

    interp = cv2.INTER_AREA if image.shape[0] > side else cv2.INTER_LINEAR
    tile = cv2.resize(image, (side, side), interpolation=interp)
    bar = np.empty((LABEL_HEIGHT, side, 3), np.uint8)
    bar[:] = BACKGROUND
    scale = 0.42
    text = label
    while len(text) > 1 and cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0] > side - 6:
        text = text[:-1]
    cv2.putText(bar, text, (3, LABEL_HEIGHT - 5), cv2.FONT_HERSHEY_SIMPLEX, scale, TEXT, 1, cv2.LINE_AA)
    return np.concatenate([bar, tile], axis=0)


def compose_strip(crops: Sequence[tuple[str, np.ndarray]], side: int) -> np.ndarray:
    """One row of equal ``side`` tiles with their labels: (LABEL_HEIGHT + side) x (n side + gaps) x 3."""
    tiles = [label_tile(img, label, side) for label, img in crops]
    gap = np.empty((LABEL_HEIGHT + side, GAP, 3), np.uint8)
    gap[:] = BACKGROUND
    row: list[np.ndarray] = []
    for i, tile in enumerate(tiles):
        row += ([gap] if i else []) + [tile]
    return np.concatenate(row, axis=1)


def place_under(frame: np.ndarray, strip: np.ndarray) -> np.ndarray:
    """The frame at its size with ``strip`` under it, both left-aligned; the canvas is as wide as the
    wider of the two (the rest is :data:`BACKGROUND`)."""
    height = frame.shape[0] + strip.shape[0]
    width = max(frame.shape[1], strip.shape[1])
    canvas = np.empty((height, width, 3), np.uint8)
    canvas[:] = BACKGROUND
    canvas[: frame.shape[0], : frame.shape[1]] = frame
    canvas[frame.shape[0] :, : strip.shape[1]] = strip
    return canvas
