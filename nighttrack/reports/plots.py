"""OPE plots, headless (Agg canvas, no pyplot state), PNG and PDF, written atomically.

pysot conventions (spec §5): success plot over overlap thresholds 0..1 with legend ``[AUC] name``;
precision plot over 0..50 px with legend ``[P@20] name``; normalised precision over 0..0.5 with the
value at 0.20; legends sorted by that value, descending; y limit = data max + 0.03. Any number of
trackers (colours and line styles cycle). The comparison plot draws the base tracker dashed and its
with-stage variants solid, one colour per pair.

Unlike pysot, the legend sits under the axes, never over a curve, and every text is at least
:data:`LEGEND_PT` points: a figure of :data:`FIGSIZE` shown at 100 dpi (as the HTML report embeds it)
is legible at 100 % zoom.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Protocol

import numpy as np

from nighttrack.benchmarks.evaluation import ALL, TrackerEval
from nighttrack.io import atomic_open
from nighttrack.ope import (
    NORM_PRECISION_THRESHOLDS,
    PRECISION_INDEX,
    PRECISION_THRESHOLDS,
    SUCCESS_THRESHOLDS,
)

log = logging.getLogger(__name__)


# The report and the comparison call these plots, so this module names only what it reads of them (as
# Protocols) instead of importing them: that import would close a circle.
class ReportLike(Protocol):
    """What :func:`plot_report` reads of a :class:`~nighttrack.reports.report.Report`."""

    benchmark: str
    attribute_names: list[str]

    def view(self, attribute: str = ALL) -> dict[str, TrackerEval]: ...

    def attribute_title(self, attribute: str) -> str: ...


class ComparisonLike(Protocol):
    """What :func:`comparison_figure` reads of a :class:`~nighttrack.reports.compare.Comparison`."""

    base: str
    stages: list[str]
    evals: dict[str, TrackerEval]

    def label(self, name: str) -> str: ...


#: Image formats written for every plot.
PLOT_FORMATS = ("png", "pdf")
#: Figure size in inches (the axes; a legend under them adds its height) and PNG resolution.
FIGSIZE = (4.4, 3.3)
DPI = 150
#: Text sizes (points): title, axis labels, tick labels, legend (and point labels).
TITLE_PT, LABEL_PT, TICK_PT, LEGEND_PT = 10.0, 9.5, 9.0, 9.0
#: Legend entries per column under the axes (more entries: a second column).
LEGEND_ROWS = 8
#: Line styles cycled after the 10 colours of matplotlib's ``tab10``.
LINESTYLES = ("-", "--", "-.", ":")
#: Headroom above the highest curve (pysot: +0.03).
Y_MARGIN = 0.03

#: kind -> (x values, x label, title word, x ticks step); the legends go under the axes (``legend_under``)
KINDS = ("success", "precision", "norm_precision")
_KINDS = {
    "success": (SUCCESS_THRESHOLDS, "Overlap threshold", "Success", 0.1),
    "precision": (PRECISION_THRESHOLDS, "Location error threshold", "Precision", 5.0),
    "norm_precision": (
        NORM_PRECISION_THRESHOLDS,
        "Normalized location error threshold",
        "Normalized precision",
        0.05,
    ),  # fmt: skip
}


def _curve(ev: TrackerEval, kind: str) -> tuple[np.ndarray, float]:
    if kind == "success":
        return ev.success_curve, ev.success_auc
    if kind == "precision":
        return ev.precision_curve, float(ev.precision_curve[PRECISION_INDEX])
    return ev.norm_precision_curve, float(ev.norm_precision_curve[PRECISION_INDEX])


def _style(i: int) -> tuple[str, str]:
    from matplotlib import colormaps

    colours = colormaps["tab10"].colors
    return colours[i % len(colours)], LINESTYLES[(i // len(colours)) % len(LINESTYLES)]


def save_figure(fig, stem: Path, formats: Iterable[str] = PLOT_FORMATS, dpi: int = DPI) -> list[Path]:
    """Write ``fig`` as ``<stem>.<fmt>`` for each format, atomically (PNG at ``dpi``); returns the paths."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    written = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        with atomic_open(path, "wb") as f:
            fig.savefig(f, format=fmt, dpi=dpi, bbox_inches="tight")
        written.append(path)
    return written


def _axes(kind: str, title: str):
    from matplotlib.figure import Figure

    xs, xlabel, word, step = _KINDS[kind]
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_xlabel(xlabel, fontsize=LABEL_PT)
    ax.set_ylabel("Success rate" if kind == "success" else word, fontsize=LABEL_PT)
    ax.set_title(f"{word} plots of OPE {title}", fontsize=TITLE_PT)
    ax.set_xlim(float(xs[0]), float(xs[-1]))
    ticks = np.arange(float(xs[0]), float(xs[-1]) + step / 2, step)
    ax.set_xticks(ticks[::2] if len(ticks) > 6 else ticks)  # every other tick: legible at this width
    ax.tick_params(labelsize=TICK_PT)
    ax.grid(visible=True, alpha=0.4)
    return fig, ax


def legend_under(ax, entries: int | None = None) -> None:
    """The axes' legend under them (outside the curves), one column per :data:`LEGEND_ROWS` entries,
    at :data:`LEGEND_PT` points; ``bbox_inches="tight"`` makes room for it when saving."""
    n = len(ax.get_legend_handles_labels()[1]) if entries is None else entries
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.16), fontsize=LEGEND_PT, frameon=False,
              ncol=max(1, -(-n // LEGEND_ROWS)), borderaxespad=0.0, handlelength=2.2)  # fmt: skip


def legend_labels(evals: Mapping[str, TrackerEval], kind: str) -> list[str]:
    """Legend entries ``[0.xxx] name`` of a plot of ``kind``, in legend order (score descending)."""
    return [label for label, _, _ in _ranked(evals, kind)]


def _ranked(evals: Mapping[str, TrackerEval], kind: str) -> list[tuple[str, str, np.ndarray]]:
    curves = {name: _curve(ev, kind) for name, ev in evals.items()}
    order = sorted(curves.items(), key=lambda kv: (-kv[1][1], kv[0]))
    return [(f"[{value:.3f}] {name}", name, curve) for name, (curve, value) in order]


def curves_figure(evals: Mapping[str, TrackerEval], kind: str, title: str):
    """The matplotlib ``Figure`` of one plot of ``kind`` for several trackers (see :func:`plot_curves`)."""
    xs = _KINDS[kind][0]
    fig, ax = _axes(kind, title)
    ymax = 0.0
    for i, (label, _, curve) in enumerate(_ranked(evals, kind)):
        colour, ls = _style(i)
        ax.plot(xs, curve, color=colour, linestyle=ls, linewidth=2, label=label)
        ymax = max(ymax, float(np.nanmax(curve)) if len(curve) else 0.0)
    ax.set_ylim(0.0, min(1.0, ymax) + Y_MARGIN)
    legend_under(ax)
    return fig


def figure_png(fig, dpi: int = DPI) -> bytes:
    """A figure as PNG bytes (in memory; for the self-contained HTML report)."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def plot_curves(
    evals: Mapping[str, TrackerEval],
    kind: str,
    out_stem: Path,
    title: str,
    formats: Iterable[str] = PLOT_FORMATS,
) -> list[Path]:
    """One plot of ``kind`` (``success``, ``precision``, ``norm_precision``) for several trackers.

    Args:
        evals: tracker name -> scores.
        out_stem: file path without extension; one file per format is written.
        title: appended to "<Kind> plots of OPE".
    """
    return save_figure(curves_figure(evals, kind, title), out_stem, formats)


def plot_report(report: ReportLike, out_dir: Path, formats: Iterable[str] = PLOT_FORMATS) -> list[Path]:
    """Success, precision and normalised precision plots for ``ALL`` and each reported attribute.

    Files: ``<out_dir>/{success,precision,norm_precision}_<ALL|attribute>.{png,pdf}`` and
    ``<out_dir>/scatter_ALL.{png,pdf}`` (success against precision).
    """
    written = []
    for attr in [ALL, *report.attribute_names]:
        view = report.view(attr)
        if not any(ev.sequences for ev in view.values()):
            log.info("attribute %s: no sequences; no plot", attr)
            continue
        title = f"on {report.benchmark}" if attr == ALL else f"- {report.attribute_title(attr)}"
        for kind in _KINDS:
            written += plot_curves(view, kind, Path(out_dir) / f"{kind}_{attr}", title, formats)
        if attr == ALL:
            written += plot_scatter(view, Path(out_dir) / "scatter_ALL", title, formats)
    return written


def plot_scatter(evals: Mapping[str, TrackerEval], out_stem: Path, title: str,
                 formats: Iterable[str] = PLOT_FORMATS) -> list[Path]:  # fmt: skip
    """Success (AUC) against precision (P@20), one point per tracker (the vision4robotics view), numbered
    by rank; the legend under the axes gives each number's run and its two scores."""
    return save_figure(scatter_figure(evals, title), out_stem, formats)


def scatter_figure(evals: Mapping[str, TrackerEval], title: str):
    """The ``Figure`` of :func:`plot_scatter`."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot(1, 1, 1)
    ranked = sorted(evals.items(), key=lambda kv: (-kv[1].success_auc, kv[0]))
    for i, (name, ev) in enumerate(ranked):
        colour, _ = _style(i)
        label = f"{i + 1}  [{ev.success_auc:.3f} / {ev.precision_20:.3f}] {name}"
        ax.scatter([ev.precision_20], [ev.success_auc], color=colour, s=40, zorder=3, label=label)
        ax.annotate(str(i + 1), (ev.precision_20, ev.success_auc), textcoords="offset points", xytext=(5, 4),
                    fontsize=LEGEND_PT, color=colour)  # fmt: skip
    ax.set_xlabel("Precision (P@20)", fontsize=LABEL_PT)
    ax.set_ylabel("Success (AUC)", fontsize=LABEL_PT)
    ax.set_title(f"Success vs precision {title}", fontsize=TITLE_PT)
    ax.tick_params(labelsize=TICK_PT)
    ax.grid(visible=True, alpha=0.4)
    ax.margins(0.15)
    legend_under(ax)
    return fig


def comparison_figure(comp: ComparisonLike, kind: str):
    """The ``Figure`` of one comparison plot: base tracker dashed, each with-stage variant solid."""
    xs = _KINDS[kind][0]
    base_ev = comp.evals[comp.base]
    fig, ax = _axes(kind, f"on {base_ev.benchmark}")
    curve, value = _curve(base_ev, kind)
    ax.plot(
        xs, curve, color="black", linestyle="--", linewidth=2, label=f"[{value:.3f}] {comp.label(comp.base)}"
    )
    ymax = float(np.nanmax(curve))
    for i, name in enumerate(comp.stages):
        curve, value = _curve(comp.evals[name], kind)
        colour, _ = _style(i)
        ax.plot(
            xs, curve, color=colour, linestyle="-", linewidth=2, label=f"[{value:.3f}] {comp.label(name)}"
        )
        ymax = max(ymax, float(np.nanmax(curve)))
    ax.set_ylim(0.0, min(1.0, ymax) + Y_MARGIN)
    legend_under(ax)
    return fig


def plot_comparison(comp: ComparisonLike, out_dir: Path, formats: Iterable[str] = PLOT_FORMATS) -> list[Path]:
    """Base tracker dashed, each with-stage variant solid; one plot per kind.

    Files: ``<out_dir>/compare_{success,precision,norm_precision}.{png,pdf}``.
    """
    written = []
    for kind in _KINDS:
        written += save_figure(comparison_figure(comp, kind), Path(out_dir) / f"compare_{kind}", formats)
    return written
