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
  than half the frame (the report's square tiles);
* :func:`tracker_region` and :func:`fill_strip` give ``track --show-stages`` its row: the region the
  tracker looks at (its search crop, or a frame-level tracker's chain window), tiles filling the
  frame's width, labels sized to the tiles, the predicted box drawn in each.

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


def tracker_region(
    frame: np.ndarray, box: Sequence[float], tracker: Any = None
) -> tuple[np.ndarray, tuple[float, float, float]]:
    """The region ``tracker`` looks at around ``box``, as its stages get it, and where it lies.

    A frame-level tracker (one with a ``region(frame_shape, box)`` method, the correlation-filter
    trackers) gives its chain window resized to its ``options.stage_size``; any other tracker the
    pysot search crop of :func:`search_crop`.

    Returns:
        ``(crop, (ox, oy, scale))``: the crop (h x w x 3 uint8 BGR) and the mapping of a frame pixel p
        into it, ``(p - o) * scale``.
    """
    region = getattr(tracker, "region", None)
    if callable(region):
        import cv2

        from .crop import working_size

        x0, y0, x1, y1 = region(frame.shape, box)
        longer = int(getattr(getattr(tracker, "options", None), "stage_size", 0) or 0)
        w, h = working_size(x1 - x0, y1 - y0, longer)
        crop = np.ascontiguousarray(frame[y0:y1, x0:x1])
        if (w, h) != (x1 - x0, y1 - y0):
            crop = cv2.resize(crop, (w, h), interpolation=cv2.INTER_AREA)
        return crop, (float(x0), float(y0), w / (x1 - x0))
    from .crop import crop_window

    instance, exemplar, context = tracker_geometry(tracker)
    x, y, w, h = (float(v) for v in box)
    side = max(1, round(context_size(max(w, 1.0), max(h, 1.0), context) * instance / exemplar))
    xmin, ymin, _, _ = crop_window((x + (w - 1) / 2, y + (h - 1) / 2), side)
    return search_crop(frame, box, tracker), (float(xmin), float(ymin), instance / side)


def label_height(tile_width: int) -> int:
    """Label bar height (px) for a tile ``tile_width`` px wide: legible at any size (at least
    :data:`LABEL_HEIGHT`, about a fourteenth of the tile)."""
    return max(LABEL_HEIGHT, int(tile_width) // 14)


def tile_size(crop_shape: Sequence[int], tiles: int, width: int, max_height: int) -> tuple[int, int]:
    """``(tile width, tile height)`` px for ``tiles`` tiles of a crop of ``crop_shape`` (H, W, ...) in a
    row ``width`` px wide: the tiles share the width (:data:`GAP` px apart) keeping the crop's aspect,
    unless the row (label included) would be taller than ``max_height``; each side at least 1 px."""
    n = max(1, tiles)
    ch, cw = int(crop_shape[0]), int(crop_shape[1])
    tw = max(MIN_TILE, (int(width) - GAP * (n - 1)) // n)
    th = max(1, round(tw * ch / cw))
    if th + label_height(tw) > max_height:
        th = max(MIN_TILE, int(max_height) - label_height(tw))
        tw = max(1, round(th * cw / ch))
    return tw, th


def fill_strip(
    crops: Sequence[tuple[str, np.ndarray]],
    width: int,
    max_height: int,
    box: Sequence[float] | None = None,
    colour: tuple[int, int, int] = (0, 255, 0),
    tile: tuple[int, int] | None = None,
) -> np.ndarray:
    """One row of equal tiles filling ``width`` px, each under a label bar, ``box`` drawn in each.

    Tiles are :func:`tile_size` (or ``tile``, ``(w, h)`` px, to keep one size over a video whose crops
    change shape: each crop is then fitted inside it, aspect kept, centred); the row is centred.
    ``box`` is (x, y, w, h) in crop pixels (see :func:`tracker_region`), drawn with a line about 1/150
    of the tile.

    Returns:
        (label + tile height) x max(``width``, row width) x 3 uint8 BGR.
    """
    import cv2

    n = max(1, len(crops))
    tw, th = tile or tile_size(crops[0][1].shape, n, width, max_height)
    lh = label_height(tw)
    row_width = n * tw + GAP * (n - 1)
    strip = np.empty((lh + th, max(int(width), row_width), 3), np.uint8)
    strip[:] = BACKGROUND
    left = (strip.shape[1] - row_width) // 2
    thick = max(2, tw // 150)
    font = lh / 40
    for i, (label, image) in enumerate(crops):
        ch, cw = image.shape[:2]
        scale = min(tw / cw, th / ch)
        nw, nh = max(1, round(cw * scale)), max(1, round(ch * scale))
        interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
        content = cv2.resize(image, (nw, nh), interpolation=interp)
        if box is not None and all(np.isfinite(box)):
            x, y, w, h = (float(v) * scale for v in box)
            cv2.rectangle(
                content, (round(x), round(y)), (round(x + w), round(y + h)), colour, thick, cv2.LINE_AA
            )
        x0 = left + i * (tw + GAP)
        ox, oy = x0 + (tw - nw) // 2, lh + (th - nh) // 2
        strip[oy : oy + nh, ox : ox + nw] = content
        text = label
        while len(text) > 1 and cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, font, 1)[0][0] > tw - 8:
            text = text[:-1]
        cv2.putText(strip, text, (x0 + 4, lh - lh // 4), cv2.FONT_HERSHEY_SIMPLEX, font, TEXT,
                    max(1, lh // 20), cv2.LINE_AA)  # fmt: skip
    return strip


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
