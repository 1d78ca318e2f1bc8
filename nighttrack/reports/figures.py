"""The paper's figures, drawn from scores and arrays (headless: Agg canvas, no pyplot state).

Each function returns a matplotlib ``Figure`` sized for one paper column (:data:`COLUMN_WIDTH` inches,
text at :data:`FONT_PT` points, legends one point smaller); write it with
:func:`~nighttrack.reports.plots.save_figure` (PNG and PDF, atomically). ``nighttrack figure``
gathers the inputs (results folders, manifests, tracker runs, bench JSON) and calls these.

* :func:`rainbow_figure`, CGDenoiser Fig. 2: success (AUC) against precision (P@20), one colour per
  tracker, one marker per enhancer, an arrow from each run without the denoiser to the same run with
  it (:func:`rainbow_arrows`), its Δ% (:func:`~nighttrack.reports.compare.gain_percent`) as label.
* :func:`cle_figure`, Figs. 1 and 12: the centre location error over the frames of one sequence for
  several runs (:func:`cle_series`), the 20 px threshold dotted, lost frames (:func:`lost_frames`)
  shaded in the run's colour.
* :func:`denoisers_figure`, the speed figure: each denoiser's speed (fps, log axis) against the
  tracking precision it gives.
* :func:`heatmap_figure`, Fig. 6: search crops with the tracker's response overlaid, one column per
  chain (raw, + enhancer, + enhancer + denoiser), ground truth (green) and prediction (red) drawn.

Boxes are (x, y, w, h) floats in pixels, 0-based; images H x W x 3 uint8 BGR.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nighttrack.ope import PRECISION_INDEX, centre_error, iou_xywh

from .compare import gain_percent
from .plots import _style

#: One paper column (IEEE two-column: 3.5 in), text size (pt) and legend size (pt).
COLUMN_WIDTH = 3.5
FONT_PT = 7.0
LEGEND_PT = 6.0
#: Markers cycled over enhancers (first seen, first served).
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "*")
#: The precision threshold drawn in the CLE figure (px): the 20 px of P@20.
CLE_THRESHOLD = float(PRECISION_INDEX)
#: A frame counts as lost when the prediction does not overlap the ground truth (IoU 0) or its centre
#: is farther than this (px) from the ground truth's: the end of the precision plot's range (0..50 px).
LOST_CLE = 50.0
#: The real-time line of the speed figure (fps).
REAL_TIME_FPS = 30.0
#: The thin line from a Δ% label to its arrow's head.
LEADER = {"arrowstyle": "-", "lw": 0.4, "alpha": 0.7, "shrinkA": 0, "shrinkB": 3}
#: Colours of the boxes in the heatmap figure (matplotlib names): ground truth and prediction.
GT_COLOUR, PRED_COLOUR = "lime", "red"


def _column_figure(height: float, width: float = COLUMN_WIDTH):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height))


def _tidy(ax, xlabel: str, ylabel: str, title: str) -> None:
    ax.set_xlabel(xlabel, fontsize=FONT_PT)
    ax.set_ylabel(ylabel, fontsize=FONT_PT)
    if title:
        ax.set_title(title, fontsize=FONT_PT)
    ax.tick_params(labelsize=LEGEND_PT)
    ax.grid(visible=True, alpha=0.35, linewidth=0.5)


# -- Fig. 2: success against precision, without -> with the denoiser ---------------------------------
@dataclass(frozen=True)
class RunScore:
    """One run's place in the rainbow figure.

    Attributes:
        label: the run's display name (its results folder's name, unique in the figure).
        tracker: tracker identity, e.g. ``siamrpnpp-alex-narrow`` (one colour each).
        enhancer: enhancer identity, e.g. ``dce`` or ``dce (official=True)``; ``none`` for the tracker
            alone (one marker each).
        denoiser: denoiser identity; ``none`` without one.
        base_key: what a run without the denoiser must share with this run to be its base (tracker,
            weights, enhancer and their options, modes); the same tuple for a base and its runs.
        precision_20: P@20 (0..1).
        success_auc: success AUC (0..1).
    """

    label: str
    tracker: str
    enhancer: str
    denoiser: str
    base_key: tuple
    precision_20: float
    success_auc: float

    @property
    def has_denoiser(self) -> bool:
        return self.denoiser != "none"


@dataclass(frozen=True)
class RainbowArrow:
    """From a run without the denoiser (``base``) to the same run with one (``run``)."""

    base: RunScore
    run: RunScore

    @property
    def d_precision(self) -> float | None:
        """Δ% of P@20 (from the 3-decimal values, as the papers compute it); ``None`` on a zero base."""
        return gain_percent(self.base.precision_20, self.run.precision_20)

    @property
    def d_success(self) -> float | None:
        """Δ% of the success AUC."""
        return gain_percent(self.base.success_auc, self.run.success_auc)

    @property
    def name(self) -> str:
        """The run's label without the base's (``+cgd`` for ``t+dce+cgd`` from ``t+dce``)."""
        b, r = self.base.label, self.run.label
        return r[len(b) :] if r.startswith(b) and len(r) > len(b) else r

    @property
    def label(self) -> str:
        """``<name> P +8.8% S +7.1%``, one decimal (``n/a`` where the base is 0)."""

        def pc(v: float | None) -> str:
            return "n/a" if v is None else f"{v:+.1f}%"

        return f"{self.name} P {pc(self.d_precision)} S {pc(self.d_success)}"


def rainbow_arrows(runs: Sequence[RunScore]) -> list[RainbowArrow]:
    """One arrow per run with a denoiser whose base (a run without one with the same ``base_key``) is
    among ``runs``; the first such base in ``runs`` order when several are. Runs with a denoiser and no
    base get no arrow (they are drawn as points)."""
    bases: dict[tuple, RunScore] = {}
    for r in runs:
        if not r.has_denoiser:
            bases.setdefault(r.base_key, r)
    return [RainbowArrow(bases[r.base_key], r) for r in runs if r.has_denoiser and r.base_key in bases]


def _first_seen(values: Sequence[str]) -> dict[str, int]:
    return {v: i for i, v in enumerate(dict.fromkeys(values))}


def rainbow_figure(runs: Sequence[RunScore], title: str = "", height: float = 3.0):
    """Success (AUC) against precision (P@20) for every run, arrows from without to with the denoiser.

    Colours: one per tracker (``tab10``, first seen first). Markers: one per enhancer. A run without
    the denoiser is a filled marker, one with it a hollow marker (the paper's dark and light symbols).
    Each arrow is labelled ``<denoiser run> P Δ% S Δ%`` at its head.
    """
    from matplotlib.lines import Line2D
    from matplotlib.text import OffsetFrom

    fig = _column_figure(height)
    ax = fig.add_subplot(1, 1, 1)
    colours = {t: _style(i)[0] for t, i in _first_seen([r.tracker for r in runs]).items()}
    markers = {e: MARKERS[i % len(MARKERS)] for e, i in _first_seen([r.enhancer for r in runs]).items()}
    for r in runs:
        c = colours[r.tracker]
        ax.scatter(
            [r.precision_20], [r.success_auc], marker=markers[r.enhancer], s=22, zorder=3, linewidths=0.9,
            facecolors="white" if r.has_denoiser else c, edgecolors=c,
        )  # fmt: skip
    arrows = rainbow_arrows(runs)
    fans: dict[str, list[RainbowArrow]] = {}
    for a in arrows:
        c = colours[a.run.tracker]
        ax.annotate(
            "", xy=(a.run.precision_20, a.run.success_auc), xytext=(a.base.precision_20, a.base.success_auc),
            arrowprops={"arrowstyle": "-|>", "color": c, "lw": 0.8, "shrinkA": 2, "shrinkB": 3}, zorder=2,
        )  # fmt: skip
        fans.setdefault(a.base.label, []).append(a)
    for (
        fan
    ) in fans.values():  # labels stacked left of the base, highest head on top, a thin line to each head
        fan.sort(key=lambda a: -a.run.success_auc)
        for k, a in enumerate(fan):
            c = colours[a.run.tracker]
            base = (a.base.precision_20, a.base.success_auc)
            ax.annotate(
                a.label, (a.run.precision_20, a.run.success_auc), xytext=(-12, 8 * ((len(fan) - 1) / 2 - k)),
                textcoords=OffsetFrom(ax.transData, base, unit="points"), fontsize=LEGEND_PT - 0.5, color=c,
                ha="right", va="center",
                arrowprops=LEADER | {"color": c},
            )  # fmt: skip

    def handle(label: str, colour, marker: str = "o", filled: bool = True) -> Line2D:
        face = colour if filled else "white"
        return Line2D([], [], color=colour, marker=marker, markerfacecolor=face, linestyle="", markersize=4,
                      label=label)  # fmt: skip

    handles = [handle(t, c, "s") for t, c in colours.items()]
    handles += [handle("no enhancer" if e == "none" else f"+ {e}", "0.3", m) for e, m in markers.items()]
    handles += [handle("without denoiser", "0.3"), handle("with denoiser", "0.3", filled=False)]
    ax.legend(handles=handles, loc="lower right", fontsize=LEGEND_PT, framealpha=0.85, handletextpad=0.3)
    _tidy(ax, "Precision (P@20)", "Success (AUC)", title)
    ax.margins(0.25)
    fig.tight_layout(pad=0.3)
    return fig


# -- Figs. 1 and 12: centre location error over time ---------------------------------------------------
def _valid_gt(gt: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(gt).all(axis=1) & (gt[:, 2] > 0) & (gt[:, 3] > 0)


def cle_series(gt: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """Centre location error per frame (px, :func:`~nighttrack.ope.centre_error`); NaN where
    the ground truth is not a box (NaN, w or h <= 0: target absent) and where the prediction is NaN.

    Args:
        gt, pred: N x 4 (x, y, w, h) px.
    """
    gt, pred = np.asarray(gt, np.float64), np.asarray(pred, np.float64)
    with np.errstate(invalid="ignore"):
        cle = centre_error(gt, pred)
    cle[~_valid_gt(gt)] = np.nan
    return cle


def lost_frames(gt: np.ndarray, pred: np.ndarray, max_cle: float = LOST_CLE) -> np.ndarray:
    """Frames (bool, N) where the run has lost the target: the ground truth is a box and the prediction
    is NaN, does not overlap it (IoU 0), or has its centre more than ``max_cle`` px away."""
    gt, pred = np.asarray(gt, np.float64), np.asarray(pred, np.float64)
    with np.errstate(invalid="ignore"):
        iou = iou_xywh(gt, pred)
        cle = centre_error(gt, pred)
        bad = ~np.isfinite(iou) | (iou <= 0) | ~np.isfinite(cle) | (cle > max_cle)
    return _valid_gt(gt) & bad


def spans(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a bool array as ``(first, last)`` frame indices, inclusive."""
    m = np.concatenate(([False], np.asarray(mask, bool), [False]))
    edges = np.flatnonzero(m[1:] != m[:-1])
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


@dataclass(frozen=True)
class CLESeries:
    """One run on one sequence: its per-frame CLE (px, NaN where undefined) and lost frames."""

    label: str
    cle: np.ndarray
    lost: np.ndarray


def cle_figure(
    series: Sequence[CLESeries],
    sequence: str,
    threshold: float = CLE_THRESHOLD,
    ymax: float | None = None,
    height: float = 2.4,
):
    """CLE against the frame index for each run, the ``threshold`` dotted (green, as in the paper); under
    it one band per run, shaded in the run's colour where it has lost the target. ``ymax``: the y limit
    (default: the data's, at least twice the threshold); a curve above it leaves the top."""
    fig = _column_figure(height)
    ax, bands = fig.subplots(
        2, 1, sharex=True, gridspec_kw={"height_ratios": [1.0, 0.06 * max(1, len(series)) + 0.04]}
    )
    top, n = 0.0, 0
    for i, s in enumerate(series):
        colour, ls = _style(i)
        n = max(n, len(s.cle))
        finite = s.cle[np.isfinite(s.cle)]
        top = max(top, float(finite.max()) if len(finite) else 0.0)
        ax.plot(
            np.arange(len(s.cle)), s.cle, color=colour, linestyle=ls, linewidth=0.9, label=s.label, zorder=3
        )
        row = len(series) - 1 - i  # the first run on top
        for a, b in spans(s.lost):
            bands.axvspan(a - 0.5, b + 0.5, ymin=row / len(series), ymax=(row + 0.85) / len(series),
                          color=colour, alpha=0.7, linewidth=0)  # fmt: skip
    ax.axhline(threshold, color="green", linestyle=":", linewidth=1.0, zorder=2, label=f"{threshold:g} px")
    ax.set_ylim(0, ymax if ymax is not None else max(top * 1.05, 2 * threshold))
    ax.set_xlim(-0.5, max(1, n) - 0.5)
    ax.legend(loc="upper left", fontsize=LEGEND_PT, framealpha=0.85)
    _tidy(ax, "", "CLE (px)", f"{sequence}: centre location error")
    bands.set_yticks([])
    bands.set_ylabel("lost", fontsize=LEGEND_PT, rotation=0, ha="right", va="center")
    bands.tick_params(labelsize=LEGEND_PT)
    bands.set_xlabel("Frame", fontsize=FONT_PT)
    fig.tight_layout(pad=0.3, h_pad=0.2)
    return fig


# -- the speed figure: each denoiser's speed against the precision it gives --------------------------
@dataclass(frozen=True)
class SpeedPoint:
    """One denoiser: ``fps`` (search crops per second, 1000 / ms per crop) and the tracker's P@20 with it."""

    label: str
    fps: float
    precision_20: float
    success_auc: float | None = None


def denoisers_figure(
    points: Sequence[SpeedPoint],
    baseline: float | None = None,
    baseline_label: str = "",
    title: str = "",
    height: float = 2.4,
    real_time: float | None = REAL_TIME_FPS,
):
    """Precision (P@20) against processing speed (fps, log axis), one labelled point per denoiser;
    ``baseline`` (the run without a denoiser) as a dashed line, ``real_time`` fps as a dotted one."""
    from matplotlib.ticker import FuncFormatter

    fig = _column_figure(height)
    ax = fig.add_subplot(1, 1, 1)
    for i, p in enumerate(points):
        colour, _ = _style(i)
        ax.scatter([p.fps], [p.precision_20], color=colour, s=22, zorder=3)
        ax.annotate(p.label, (p.fps, p.precision_20), textcoords="offset points", xytext=(4, 3),
                    fontsize=LEGEND_PT, color=colour)  # fmt: skip
    if baseline is not None:
        label = baseline_label or "no denoiser"
        ax.axhline(baseline, color="0.4", linestyle="--", linewidth=0.8, label=label)
    ax.set_xscale("log")
    if real_time is not None:
        ax.axvline(real_time, color="green", linestyle=":", linewidth=0.9, label=f"{real_time:g} fps")
    if baseline is not None or real_time is not None:
        ax.legend(loc="best", fontsize=LEGEND_PT, framealpha=0.85)
    _tidy(ax, "Denoiser speed (fps, search crops)", "Precision (P@20)", title)
    plain = FuncFormatter(lambda v, _: f"{v:g}")  # 10, 20, 50 rather than 2 x 10^1 on the log axis
    ax.xaxis.set_major_formatter(plain)
    ax.xaxis.set_minor_formatter(plain)
    ax.tick_params(which="both", labelsize=LEGEND_PT)
    ax.margins(x=0.3, y=0.25)
    fig.tight_layout(pad=0.3)
    return fig


# -- Fig. 6: the response map on the search crop, per chain ------------------------------------------
@dataclass
class HeatmapPanel:
    """One search crop as a tracker saw it, with its response.

    Attributes:
        title: the chain (e.g. ``raw``, ``+ dce``, ``+ dce + cgd``).
        crop: S x S x 3 uint8 BGR, after the chain's stages.
        response: S x S float in [0, 1] on the crop's pixel grid, NaN where the tracker has no cell
            (:meth:`~nighttrack.trackers.base.SiameseTracker.response_on_crop`); NaN is not drawn.
        gt, pred: boxes in crop px (x, y, w, h), or ``None``.
        note: a short line under the title (e.g. the IoU).
    """

    title: str
    crop: np.ndarray
    response: np.ndarray
    gt: tuple[float, float, float, float] | None = None
    pred: tuple[float, float, float, float] | None = None
    note: str = ""


def heatmap_figure(
    rows: Sequence[Sequence[HeatmapPanel]], row_labels: Sequence[str] = (), alpha: float = 0.45
):
    """A grid of panels (one row per frame, one column per chain): each crop, its response (``jet``, 0..1)
    blended over it, the ground truth (green) and the prediction (red)."""
    from matplotlib.patches import Rectangle

    cols = max(len(r) for r in rows)
    side = COLUMN_WIDTH / cols
    fig = _column_figure(side * len(rows) + 0.25, COLUMN_WIDTH)
    axes = fig.subplots(len(rows), cols, squeeze=False)
    for i, row in enumerate(rows):
        for j in range(cols):
            ax = axes[i][j]
            ax.set_xticks([])
            ax.set_yticks([])
            if j >= len(row):
                ax.axis("off")
                continue
            p = row[j]
            ax.imshow(p.crop[..., ::-1], interpolation="bilinear")
            ax.imshow(p.response, cmap="jet", vmin=0.0, vmax=1.0, alpha=alpha, interpolation="bilinear")
            for box, colour in ((p.gt, GT_COLOUR), (p.pred, PRED_COLOUR)):
                if box is not None and np.all(np.isfinite(box)):
                    x, y, w, h = box
                    rect = Rectangle((x - 0.5, y - 0.5), w, h, fill=False, edgecolor=colour, linewidth=0.9)
                    ax.add_patch(rect)
            ax.set_xlim(-0.5, p.crop.shape[1] - 0.5)
            ax.set_ylim(p.crop.shape[0] - 0.5, -0.5)
            text = p.title + (f"\n{p.note}" if p.note else "")
            ax.set_title(text, fontsize=LEGEND_PT, pad=2)
            if j == 0 and i < len(row_labels):
                ax.set_ylabel(row_labels[i], fontsize=LEGEND_PT)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.01, top=0.9, wspace=0.04, hspace=0.25)
    return fig
