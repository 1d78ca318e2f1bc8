"""The tracker runs behind ``nighttrack figure heatmap`` (Fig. 6): one OPE pass per chain, the search
crop and the response kept at the chosen frames.

Each chain (the tracker alone, with the enhancer, with the enhancer and the denoiser) tracks the
sequence from frame 0 (initialised on its ground truth, as OPE does) to the last chosen frame, so each
panel shows where that chain was looking: the crop it cut around its own previous box
(:attr:`~nighttrack.trackers.base.SiameseTracker.last_window`), after its stages, and its response
(:meth:`~nighttrack.trackers.base.SiameseTracker.response_on_crop`). Boxes are (x, y, w, h) px.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nighttrack.errors import InputContractError


def chains_of(spec) -> list[tuple[str, object]]:
    """``[(column title, RunSpec)]``: the tracker alone, + the enhancer, + the enhancer + the denoiser
    (the steps that ``spec`` has; at least one stage is needed)."""
    if not spec.has_stages:
        raise InputContractError(
            "heatmap: give --enhancer and/or --denoiser (the columns compare the stages)"
        )
    out = [("raw", spec.replace(enhancer="none", denoiser="none"))]
    if spec.enhancer != "none":
        out.append((f"+ {spec.enhancer}", spec.replace(denoiser="none")))
    if spec.denoiser != "none":
        title = f"+ {spec.enhancer} + {spec.denoiser}" if spec.enhancer != "none" else f"+ {spec.denoiser}"
        out.append((title, spec))
    return out


def check_frames(frames: Sequence[int], length: int, sequence: str) -> list[int]:
    """The ``--frame`` values, sorted and unique; each a tracked frame: 1 <= N < ``length``."""
    out = sorted(set(int(n) for n in frames))
    for n in out:
        if not 1 <= n < length:
            raise InputContractError(
                f"--frame {n}: sequence {sequence} has frames 0..{length - 1}; the response map needs a "
                "tracked frame, 1 or later"
            )
    return out


def crop_box(box: Sequence[float], window: tuple[float, float, int], instance: int) -> tuple[float, ...]:
    """A frame box (x, y, w, h px) in the coordinates of the search crop cut at ``window``
    (``(cx, cy, side)``, see :func:`nighttrack.crop.get_subwindow`) and resized to ``instance`` px."""
    from nighttrack.crop import crop_window

    cx, cy, side = window
    xmin, ymin, _, _ = crop_window((cx, cy), side)
    scale = instance / side
    x, y, w, h = (float(v) for v in box)
    return ((x - xmin) * scale, (y - ymin) * scale, w * scale, h * scale)


def track_panels(spec, sequence, frames: Sequence[int], title: str) -> list[tuple[object, tuple]]:
    """``(HeatmapPanel, predicted box in frame px)`` per frame in ``frames`` (sorted, >= 1) for the
    chain of ``spec`` on ``sequence`` (tracked from frame 0; the boxes are those of an OPE run).

    Raises:
        InputContractError: a tracker that exposes no response map.
    """
    import torch

    from nighttrack.benchmarks import iou_xywh
    from nighttrack.crop import get_subwindow, pad_colour
    from nighttrack.reports.figures import HeatmapPanel
    from nighttrack.stage_tiles import stage_crops

    tracker = spec.build_tracker()
    if not hasattr(tracker, "response_on_crop"):
        raise InputContractError(f"--tracker {spec.tracker}: this tracker exposes no response map")
    first = sequence.frame(0)
    tracker.init(first, sequence.init_box)
    pad = pad_colour(first, official=getattr(tracker, "official", False))
    instance = int(tracker.params.instance_size)
    wanted, panels = set(frames), []
    for i in range(1, max(frames) + 1):
        frame = sequence.frame(i)
        box = tracker.track(frame).box
        if i not in wanted:
            continue
        response, window = tracker.response_on_crop(), tracker.last_window
        crop = get_subwindow(frame, window[:2], instance, window[2], pad)
        with torch.inference_mode():
            crop = stage_crops(crop, tracker.preprocess)[-1][1]
        gt = np.asarray(sequence.groundtruth[i], np.float64)
        iou = float(iou_xywh(gt[None], np.asarray(box, np.float64)[None])[0])
        note = f"IoU {iou:.2f}, peak {float(np.nanmax(response)):.2f}"
        gt_box = crop_box(gt, window, instance) if np.isfinite(gt).all() else None
        panel = HeatmapPanel(title, crop, response, gt_box, crop_box(box, window, instance), note)
        panels.append((panel, tuple(float(v) for v in box)))
    return panels
