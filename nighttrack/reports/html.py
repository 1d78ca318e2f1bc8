"""The self-contained HTML report: one file per benchmark that opens from disk (no server, no assets).

Sections: the overall table; the success, precision and normalised precision plots; per-attribute
tables and plots; the with/without comparisons with Δ%; a per-sequence table (sortable by any column:
click a header; a second click reverses); and, per sequence, thumbnail strips of the search crop raw
and after each stage (:mod:`nighttrack.stage_tiles`, the tiles of ``track --show-stages``).

Plots are PNGs and thumbnails JPEGs, both base64 ``data:`` URIs; CSS and the sorting script are inline.
Tables print 3 decimals; each numeric cell keeps its full-precision value in ``data-v`` for sorting.
"""

from __future__ import annotations

import base64
import html
import logging
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nighttrack.benchmarks.benchmark import Benchmark
from nighttrack.benchmarks.evaluation import ALL
from nighttrack.bootstrap import record_interval_text
from nighttrack.io import atomic_write_text
from nighttrack.tables import DECIMALS

from .compare import SCORES, Comparison
from .report import Report

log = logging.getLogger(__name__)

#: File name of the report under the report folder.
HTML_NAME = "report.html"
#: Resolution of the embedded plots (dots per inch) and thumbnail tile side (px).
HTML_DPI = 100
THUMB_SIDE = 96
#: JPEG quality of the thumbnails.
JPEG_QUALITY = 88

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.5em auto;max-width:1200px;
color:#222;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left}
th{background:#f2f2f2}
table.sortable th{cursor:pointer;user-select:none}
table.sortable th[aria-sort=ascending]::after{content:" \\25B2"}
table.sortable th[aria-sort=descending]::after{content:" \\25BC"}
tbody tr:nth-child(even){background:#fafafa}
.plots img{width:32%;min-width:300px;margin:.2em}
.note{color:#555;font-size:.85em}
.strip{margin:.3em 0}.strip img{display:block;image-rendering:auto}
.strip span{font-size:.8em;color:#555}
.gain-pos{color:#070}.gain-neg{color:#a00}
""".strip()

#: Sorting: numbers by their data-v (or text) value, '-' / missing last; other cells as text.
SCRIPT = """
(function(){
function key(cell){
  var v = cell.getAttribute('data-v'); if (v === null) v = cell.textContent.trim();
  var n = parseFloat(v);
  return (v !== '' && !isNaN(n) && isFinite(v)) ? {n: n} : {s: v.toLowerCase()};
}
function cmp(a, b){
  if ('n' in a && 'n' in b) return a.n - b.n;
  if ('n' in a) return -1; if ('n' in b) return 1;
  return a.s < b.s ? -1 : a.s > b.s ? 1 : 0;
}
function sortBy(table, index, th){
  var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
  var asc = th.getAttribute('aria-sort') !== 'ascending';
  Array.prototype.forEach.call(table.tHead.rows[0].cells, function(h){ h.removeAttribute('aria-sort'); });
  th.setAttribute('aria-sort', asc ? 'ascending' : 'descending');
  rows.sort(function(r1, r2){
    var c = cmp(key(r1.cells[index]), key(r2.cells[index]));
    return asc ? c : -c;
  });
  rows.forEach(function(r){ body.appendChild(r); });
}
Array.prototype.forEach.call(document.querySelectorAll('table.sortable'), function(table){
  Array.prototype.forEach.call(table.tHead.rows[0].cells, function(th, i){
    th.addEventListener('click', function(){ sortBy(table, i, th); });
  });
});
})();
""".strip()


@dataclass
class Strip:
    """One thumbnail strip of a sequence.

    Attributes:
        title: what it shows (the run whose stages these are).
        image: the strip, H x W x 3 uint8 BGR (:func:`nighttrack.stage_tiles.compose_strip`).
    """

    title: str
    image: np.ndarray


# -- small pure helpers --------------------------------------------------------------------------------
def fmt(value: float | None) -> str:
    """3 decimals, ``-`` for ``None`` / NaN."""
    return "-" if value is None or not np.isfinite(value) else f"{value:.{DECIMALS}f}"


def data_uri(data: bytes, mime: str) -> str:
    """``data:<mime>;base64,...`` for embedding."""
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def jpeg_bytes(image: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """A BGR uint8 image as JPEG bytes."""
    import cv2

    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:  # pragma: no cover - OpenCV always encodes uint8 BGR
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()


def _cell(value: float | None, tag: str = "td") -> str:
    if value is None or not np.isfinite(value):
        return f"<{tag}>-</{tag}>"
    return f'<{tag} data-v="{value!r}">{fmt(value)}</{tag}>'


def html_table(
    headers: Sequence[str], rows: Iterable[Sequence[str]], sortable: bool = False, id: str = ""
) -> str:
    """A table from header texts and rows of ready ``<td>`` cells."""
    cls = ' class="sortable"' if sortable else ""
    ident = f' id="{html.escape(id)}"' if id else ""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(r) + "</tr>" for r in rows)
    return f"<table{cls}{ident}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def score_table(rep: Report, attribute: str = ALL, id: str = "") -> str:
    """The ranked table of ``rep`` (ALL or one attribute): tracker, success, P@20, norm. P@20, frames, fps."""
    headers = ["Tracker", "Success", "Prec@20", "NormP@20", "Sequences", "Frames"]
    headers += ["FPS"] if rep.has_fps and attribute == ALL else []
    rows = []
    for name, ev in rep.view(attribute).items():
        row = [f"<td>{html.escape(name)}</td>", _cell(ev.success_auc), _cell(ev.precision_20),
               _cell(ev.norm_precision_20), f'<td data-v="{len(ev.sequences)}">{len(ev.sequences)}</td>',
               f'<td data-v="{ev.frames}">{ev.frames}</td>']  # fmt: skip
        if len(headers) == 7:
            fps = rep.evals[name].fps
            row.append("<td>-</td>" if fps is None else f'<td data-v="{fps!r}">{fps:.1f}</td>')
        rows.append(row)
    return html_table(headers, rows, sortable=True, id=id)


def comparison_table(comp: Comparison) -> str:
    """The with/without table: each score with its Δ% against the base (from 3-decimal values) and, when
    the comparison has them, its 95 % paired bootstrap interval."""
    headers = ["Tracker", *SCORES.values()]
    rows = []
    for row in comp.rows():
        cells = [f"<td>{html.escape(row['label'])}</td>"]
        for key in SCORES:
            gain = row[f"d_{key}"]
            text = fmt(row[key])
            if gain is not None:
                cls = "gain-pos" if gain > 0 else "gain-neg" if gain < 0 else ""
                bounds = record_interval_text(row.get(f"ci_{key}"))
                text += f' <span class="{cls}">({gain:+.2f}%{" " + bounds if bounds else ""})</span>'
            cells.append(f'<td data-v="{row[key]!r}">{text}</td>')
        rows.append(cells)
    return html_table(headers, rows)


def sequence_table(rep: Report, benchmark: Benchmark | None = None) -> str:
    """Per sequence: frames, attributes, and each tracker's AUC, P@20 and norm. P@20; sortable."""
    names = list(rep.evals)
    scores = {n: ev.sequence_scores() for n, ev in rep.evals.items()}
    seqs = list(dict.fromkeys(s for ev in rep.evals.values() for s in ev.sequences))
    attrs: dict[str, str] = {}
    frames: dict[str, int] = {}
    if benchmark is not None:
        for seq in benchmark.sequences:
            attrs[seq.name] = " ".join(a for a, on in seq.attributes.items() if on)
            frames[seq.name] = len(seq.groundtruth)
    headers = ["Sequence", "Frames"] + (["Attributes"] if any(attrs.values()) else [])
    headers += [f"{n} {h}" for n in names for h in ("AUC", "P@20", "NP@20")]
    rows = []
    for seq in seqs:
        n_frames = frames.get(seq) or next((s[seq]["frames"] for s in scores.values() if seq in s), 0)
        row = [f'<td><a href="#crops-{html.escape(seq)}">{html.escape(seq)}</a></td>',
               f'<td data-v="{n_frames}">{n_frames}</td>']  # fmt: skip
        if "Attributes" in headers:
            row.append(f"<td>{html.escape(attrs.get(seq, ''))}</td>")
        for n in names:
            sc = scores[n].get(seq)
            keys = ("success_auc", "precision_20", "norm_precision_20")
            row += [_cell(None if sc is None else sc[k]) for k in keys]
        rows.append(row)
    return html_table(headers, rows, sortable=True, id="sequences")


def _img(data: bytes, alt: str, mime: str = "image/png") -> str:
    return f'<img alt="{html.escape(alt)}" src="{data_uri(data, mime)}">'


def _plots(figures: Mapping[str, bytes]) -> str:
    return '<div class="plots">' + "".join(_img(png, alt) for alt, png in figures.items()) + "</div>"


def report_figures(rep: Report, attribute: str = ALL, dpi: int = HTML_DPI) -> dict[str, bytes]:
    """``{alt text: PNG bytes}``: the success, precision and normalised precision plots of one view."""
    from .plots import KINDS, curves_figure, figure_png

    view = rep.view(attribute)
    title = f"on {rep.benchmark}" if attribute == ALL else f"- {attribute}"
    return {f"{kind} {attribute}": figure_png(curves_figure(view, kind, title), dpi) for kind in KINDS}


def comparison_figures(comp: Comparison, dpi: int = HTML_DPI) -> dict[str, bytes]:
    """``{alt text: PNG bytes}`` of the three comparison plots (base dashed)."""
    from .plots import KINDS, comparison_figure, figure_png

    return {f"compare {kind} {comp.base}": figure_png(comparison_figure(comp, kind), dpi) for kind in KINDS}


# -- the page -------------------------------------------------------------------------------------------
def render_html(
    rep: Report,
    benchmark: Benchmark | None = None,
    comparisons: Sequence[Comparison] = (),
    thumbnails: Mapping[str, Sequence[Strip]] | None = None,
    plots: bool = True,
) -> str:
    """The whole report page as one string (see the module docstring for its sections)."""
    esc = html.escape
    n_seq = max((len(e.sequences) for e in rep.evals.values()), default=0)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>OPE on {esc(rep.benchmark)} (rule {esc(rep.rule)})</title>",
        f"<style>{CSS}</style></head><body>",
        f"<h1>OPE on {esc(rep.benchmark)}</h1>",
        f'<p class="note">{n_seq} sequences, {len(rep.evals)} trackers, rule <b>{esc(rep.rule)}</b>; '
        f"written {time.strftime('%Y-%m-%d %H:%M:%S')}. Click a column header to sort.</p>",
        "<h2>Overall</h2>",
        score_table(rep, ALL, id="overall"),
    ]
    parts += [f'<p class="note">note: {esc(n)}</p>' for n in rep.notes + rep.sequence_notes()]
    if plots and rep.evals:
        parts.append(_plots(report_figures(rep)))
    shown = rep.shown_attributes()
    if shown:
        parts.append("<h2>Per attribute</h2>")
        for attr in shown:
            parts += [f"<h3>{esc(attr)}</h3>", score_table(rep, attr, id=f"attr-{attr}")]
            if plots:
                parts.append(_plots(report_figures(rep, attr)))
    if comparisons:
        parts.append("<h2>With and without a stage</h2>")
        for comp in comparisons:
            parts += [f"<h3>{esc(comp.label(comp.base))}</h3>", comparison_table(comp)]
            if plots:
                parts.append(_plots(comparison_figures(comp)))
    parts += ["<h2>Per sequence</h2>", sequence_table(rep, benchmark)]
    if thumbnails:
        parts.append("<h2>Search crops, raw and after each stage (first frame)</h2>")
        for seq, strips in thumbnails.items():
            parts.append(f'<h3 id="crops-{esc(seq)}">{esc(seq)}</h3>')
            for strip in strips:
                img = _img(jpeg_bytes(strip.image), f"{seq} {strip.title}", "image/jpeg")
                parts.append(f'<div class="strip"><span>{esc(strip.title)}</span>{img}</div>')
    parts += [f"<script>{SCRIPT}</script>", "</body></html>"]
    return "\n".join(parts) + "\n"


def write_html(
    rep: Report,
    out: str | os.PathLike,
    benchmark: Benchmark | None = None,
    comparisons: Sequence[Comparison] = (),
    thumbnails: Mapping[str, Sequence[Strip]] | None = None,
    plots: bool = True,
) -> Path:
    """Write :func:`render_html` to ``out`` (a folder: ``<out>/report.html``; or a ``.html`` path)."""
    out = Path(out)
    path = out if out.suffix.lower() in (".html", ".htm") else out / HTML_NAME
    written = atomic_write_text(path, render_html(rep, benchmark, comparisons, thumbnails, plots))
    rep.files.append(written)
    return written


# -- comparisons found from run names -----------------------------------------------------------------
def split_run_name(name: str) -> tuple[str, list[str], str]:
    """``tracker[-variant][+stage...][_mode...]`` -> (head, stages, mode suffix incl. its ``_``)."""
    head, *stages = name.split("+")
    suffix = ""
    last = stages[-1] if stages else head
    if "_" in last:
        last, suffix = last.split("_", 1)[0], "_" + last.split("_", 1)[1]
        if stages:
            stages[-1] = last
        else:
            head = last
    return head, stages, suffix


def stage_pairs(names: Iterable[str]) -> dict[str, list[str]]:
    """``{base run: [runs with one more stage]}`` among ``names`` (e.g. ``t`` -> ``[t+dce]``,
    ``t+dce`` -> ``[t+dce+cgd]``): the with/without pairs of run names that are both present."""
    present = list(dict.fromkeys(names))
    pairs: dict[str, list[str]] = {}
    for name in present:
        head, stages, suffix = split_run_name(name)
        for i in range(len(stages)):
            base = "+".join([head, *stages[:i], *stages[i + 1 :]]) + suffix
            if base in present and base != name:
                pairs.setdefault(base, []).append(name)
    return pairs


def auto_comparisons(rep: Report) -> list[Comparison]:
    """A :class:`Comparison` per base run with a with-stage run in ``rep`` (see :func:`stage_pairs`)."""
    from .compare import compare

    return [compare(rep, base, stages) for base, stages in stage_pairs(rep.evals).items()]


# -- thumbnails recomputed from the manifests ---------------------------------------------------------
def run_chain(folder: Path):
    """The stage chain of the run in ``folder`` from its ``manifest.json``, built on the CPU; ``None``
    when there is no manifest or the run has no stage."""
    import dataclasses

    from nighttrack.manifest import read_manifest
    from nighttrack.pipeline import RunSpec

    record = read_manifest(folder) or {}
    if not record.get("search_stages"):
        return None
    names = {f.name for f in dataclasses.fields(RunSpec)}
    spec = RunSpec(**{k: v for k, v in record.items() if k in names}).replace(device="cpu")
    return spec.build_chain()


def first_valid_frame(groundtruth: np.ndarray) -> int | None:
    """Index of the first ground-truth row with finite values and w, h > 0 (``None`` if none)."""
    gt = np.asarray(groundtruth, dtype=np.float64)
    ok = np.all(np.isfinite(gt), axis=1) & (gt[:, 2] > 0) & (gt[:, 3] > 0)
    return int(np.argmax(ok)) if ok.any() else None


def recompute_thumbnails(
    results_root: str | os.PathLike,
    benchmark: Benchmark,
    trackers: Iterable[str],
    side: int = THUMB_SIDE,
) -> dict[str, list[Strip]]:
    """Per sequence, one strip per run with stages (raw crop, then each stage's output), recomputed on
    the first frame with a valid box: the search crop around that ground-truth box (pysot geometry) run
    through the chain rebuilt from the run's ``manifest.json``. With no run having stages, the raw crop
    alone. Runs whose chain cannot be rebuilt are left out with a warning; unreadable frames too."""
    from nighttrack.errors import NightTrackError
    from nighttrack.results import tracker_dir
    from nighttrack.stage_tiles import compose_strip, search_crop, stage_crops

    chains = {}
    for name in trackers:
        try:
            chain = run_chain(tracker_dir(results_root, benchmark.name, name))
        except (NightTrackError, OSError, ValueError, TypeError) as exc:
            log.warning("thumbnails: no chain for %s (%s)", name, str(exc).splitlines()[0])
            continue
        if chain is not None:
            chains[name] = chain
    out: dict[str, list[Strip]] = {}
    for seq in benchmark.sequences:
        index = first_valid_frame(seq.groundtruth)
        if index is None or index >= len(seq.frames):
            continue
        try:
            crop = search_crop(seq.frame(index), seq.groundtruth[index])
        except (NightTrackError, OSError) as exc:
            log.warning("thumbnails: %s frame %d unreadable (%s)", seq.name, index, exc)
            continue
        strips = [
            Strip(name, compose_strip(stage_crops(crop, chain), side)) for name, chain in chains.items()
        ]
        out[seq.name] = strips or [Strip("raw", compose_strip(stage_crops(crop), side))]
    return out
