"""The self-contained HTML report: one file per benchmark that opens from disk (no server, no assets).

Sections: the overall table; the success, precision and normalised precision plots; per-attribute
tables and plots (attributes by their full names); the with/without comparisons with Δ%; a
per-sequence table (sortable by any column: click a header; a second click reverses; folded when
large); and, per sequence, one strip of the search crop raw and after each run's stages
(:mod:`nighttrack.stage_tiles`, the tiles of ``track --show-stages``), dark tiles brightened for display
(their label gives the gain).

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
from .report import FPS_HEADER, Report

log = logging.getLogger(__name__)

#: File name of the report under the report folder.
HTML_NAME = "report.html"
#: Resolution of the embedded plots (dots per inch: shown at their own size) and thumbnail tile side (px).
HTML_DPI = 100
THUMB_SIDE = 176
#: A tile is brightened for display when its 99th-percentile value is below DARK_P99 (0-255): by the gain
#: that brings that percentile to DISPLAY_P99, at most MAX_DISPLAY_GAIN.
DARK_P99, DISPLAY_P99, MAX_DISPLAY_GAIN = 96.0, 220.0, 12.0
#: What the thumbnail strips show.
THUMBS_NOTE = (
    '<p class="note">The ground-truth box in green. A label with a gain (x4.0) marks a tile brightened '
    "for display only: the crop itself is that much darker.</p>"
)
#: The per-sequence table is folded (a click opens it) above this many runs or sequences.
FOLD_RUNS, FOLD_SEQUENCES = 4, 40
#: JPEG quality of the thumbnails.
JPEG_QUALITY = 88

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.5em auto;max-width:1360px;
color:#222;padding:0 1em;font-size:15px}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left}
th{background:#f2f2f2}
table.sortable th{cursor:pointer;user-select:none}
table.sortable th[aria-sort=ascending]::after{content:" \\25B2"}
table.sortable th[aria-sort=descending]::after{content:" \\25BC"}
tbody tr:nth-child(even){background:#fafafa}
.plots{display:flex;flex-wrap:wrap;gap:.4em;align-items:flex-start}
.plots img{max-width:100%;height:auto}
.wide{overflow-x:auto;max-width:100%}
#sequences th.group{white-space:normal;border-bottom:2px solid #999;font-size:.9em}
details summary{cursor:pointer;color:#235;margin:.4em 0}
abbr{text-decoration:underline dotted}
.note{color:#555;font-size:.9em}
.strips{display:flex;flex-wrap:wrap;gap:1em}
.strip{margin:.3em 0}.strip img{display:block;max-width:100%;height:auto}
.strip span{font-size:.9em;color:#333;font-weight:600}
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
  Array.prototype.forEach.call(last(table).cells, function(h){ h.removeAttribute('aria-sort'); });
  th.setAttribute('aria-sort', asc ? 'ascending' : 'descending');
  rows.sort(function(r1, r2){
    var c = cmp(key(r1.cells[index]), key(r2.cells[index]));
    return asc ? c : -c;
  });
  rows.forEach(function(r){ body.appendChild(r); });
}
function last(table){ return table.tHead.rows[table.tHead.rows.length - 1]; }
Array.prototype.forEach.call(document.querySelectorAll('table.sortable'), function(table){
  Array.prototype.forEach.call(last(table).cells, function(th, i){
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
    headers: Sequence[str],
    rows: Iterable[Sequence[str]],
    sortable: bool = False,
    id: str = "",
    groups: Sequence[tuple[str, int]] = (),
) -> str:
    """A table from header texts and rows of ready ``<td>`` cells; ``groups`` (``(text, columns)``) adds a
    header row above, each text over that many columns (sorting uses the last header row)."""
    cls = ' class="sortable"' if sortable else ""
    ident = f' id="{html.escape(id)}"' if id else ""
    top = "".join(f'<th colspan="{n}" class="group">{html.escape(t)}</th>' for t, n in groups)
    head = (
        (f"<tr>{top}</tr>" if groups else "")
        + "<tr>"
        + "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    )
    body = "".join("<tr>" + "".join(r) + "</tr>" for r in rows)
    return f"<table{cls}{ident}><thead>{head}</tr></thead><tbody>{body}</tbody></table>"


def score_table(rep: Report, attribute: str = ALL, id: str = "") -> str:
    """The ranked table of ``rep`` (ALL or one attribute): tracker, success, P@20, norm. P@20, frames, fps."""
    headers = ["Tracker", "Success", "Prec@20", "NormP@20", "Sequences", "Frames"]
    headers += [FPS_HEADER] if rep.has_fps and attribute == ALL else []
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
    """Per sequence: frames, attributes (codes, their full names on hover and in a key under the table),
    and each tracker's AUC, P@20 and norm. P@20; sortable; in a box that scrolls sideways, never the
    page."""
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
    # each run's name once, over its three columns; it may wrap after each - and + (zero-width spaces)
    groups = [("", len(headers))] + [(n.replace("-", "-\u200b").replace("+", "+\u200b"), 3) for n in names]
    headers += [h for _ in names for h in ("AUC", "P@20", "NP@20")]
    rows = []
    for seq in seqs:
        n_frames = frames.get(seq) or next((s[seq]["frames"] for s in scores.values() if seq in s), 0)
        row = [f'<td><a href="#crops-{html.escape(seq)}">{html.escape(seq)}</a></td>',
               f'<td data-v="{n_frames}">{n_frames}</td>']  # fmt: skip
        if "Attributes" in headers:
            codes = attrs.get(seq, "").split()
            long = rep.attribute_long_names
            cell = " ".join(
                f'<abbr title="{html.escape(long.get(c, c))}">{html.escape(c)}</abbr>' for c in codes
            )
            row.append(f'<td data-v="{html.escape(" ".join(codes))}">{cell}</td>')
        for n in names:
            sc = scores[n].get(seq)
            keys = ("success_auc", "precision_20", "norm_precision_20")
            row += [_cell(None if sc is None else sc[k]) for k in keys]
        rows.append(row)
    table = (
        f'<div class="wide">{html_table(headers, rows, sortable=True, id="sequences", groups=groups)}</div>'
    )
    shown = list(dict.fromkeys(c for seq in seqs for c in attrs.get(seq, "").split()))
    if shown:
        key = ", ".join(
            f"<b>{html.escape(c)}</b> {html.escape(rep.attribute_long_names.get(c, c))}" for c in shown
        )
        table += f'<p class="note">Attributes: {key}.</p>'
    return table


def _img(data: bytes, alt: str, mime: str = "image/png") -> str:
    return f'<img alt="{html.escape(alt)}" src="{data_uri(data, mime)}">'


def _plots(figures: Mapping[str, bytes]) -> str:
    return '<div class="plots">' + "".join(_img(png, alt) for alt, png in figures.items()) + "</div>"


def report_figures(rep: Report, attribute: str = ALL, dpi: int = HTML_DPI) -> dict[str, bytes]:
    """``{alt text: PNG bytes}``: the success, precision and normalised precision plots of one view."""
    from .plots import KINDS, curves_figure, figure_png

    view = rep.view(attribute)
    title = f"on {rep.benchmark}" if attribute == ALL else f"- {rep.attribute_title(attribute)}"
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
            parts += [f"<h3>{esc(rep.attribute_title(attr))}</h3>", score_table(rep, attr, id=f"attr-{attr}")]
            if plots:
                parts.append(_plots(report_figures(rep, attr)))
    if comparisons:
        parts.append("<h2>With and without a stage</h2>")
        for comp in comparisons:
            versus = ", ".join(comp.label(n) for n in comp.stages)
            parts += [f"<h3>{esc(versus)} against {esc(comp.label(comp.base))}</h3>", comparison_table(comp)]
            if plots:
                parts.append(_plots(comparison_figures(comp)))
    parts.append("<h2>Per sequence</h2>")
    fold = len(rep.evals) > FOLD_RUNS or n_seq > FOLD_SEQUENCES
    parts.append(f"<details{'' if fold else ' open'}><summary>{n_seq} sequences x {len(rep.evals)} runs: "
                 "AUC, P@20 and norm. P@20 of each (click to fold or unfold)</summary>"
                 f"{sequence_table(rep, benchmark)}</details>")  # fmt: skip
    if thumbnails:
        parts.append("<h2>Search crops on the first frame: raw, then after each run's stages</h2>")
        parts.append(THUMBS_NOTE)
        parts.append('<div class="strips">')
        for seq, strips in thumbnails.items():
            for strip in strips:
                img = _img(jpeg_bytes(strip.image), f"{seq} {strip.title}", "image/jpeg")
                parts.append(f'<div class="strip" id="crops-{esc(seq)}"><span>{esc(seq)}</span>{img}</div>')
        parts.append("</div>")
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


def auto_comparisons(rep: Report, resamples: int = 0, seed: int = 0) -> list[Comparison]:
    """A :class:`Comparison` per base run with a with-stage run in ``rep`` (see :func:`stage_pairs`), with
    the paired bootstrap intervals of ``resamples`` (0: none; a pair scored on different sequences gets
    none)."""
    from nighttrack.errors import InputContractError

    from .compare import compare

    out = []
    for base, stages in stage_pairs(rep.evals).items():
        try:
            out.append(compare(rep, base, stages, resamples=resamples, seed=seed))
        except InputContractError:  # different sequence sets (--skip-bad): the gains without intervals
            out.append(compare(rep, base, stages))
    return out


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


def brighten_for_display(image: np.ndarray) -> tuple[np.ndarray, float]:
    """``(image, gain)``: a dark tile (99th percentile below :data:`DARK_P99`) scaled so that percentile
    reaches :data:`DISPLAY_P99` (gain at most :data:`MAX_DISPLAY_GAIN`), else ``(image, 1.0)``. For the
    eye only: scores never see it. ``image``: H x W x 3 uint8."""
    p99 = float(np.percentile(image, 99))
    if p99 >= DARK_P99:
        return image, 1.0
    gain = min(MAX_DISPLAY_GAIN, DISPLAY_P99 / max(p99, 1.0))
    return np.clip(image.astype(np.float32) * gain + 0.5, 0, 255).astype(np.uint8), gain


def outline_target(image: np.ndarray, box: Sequence[float]) -> np.ndarray:
    """A copy of the search crop ``image`` (S x S, centred on the box, pysot geometry) with the box
    ``(x, y, w, h)`` drawn in green where the tracker sees it."""
    import cv2

    from nighttrack.crop import context_size
    from nighttrack.stage_tiles import CONTEXT_AMOUNT, EXEMPLAR_SIZE

    side = image.shape[0]
    w, h = max(float(box[2]), 1.0), max(float(box[3]), 1.0)
    scale = EXEMPLAR_SIZE / context_size(w, h, CONTEXT_AMOUNT)  # crop px per frame px
    cx = cy = (side - 1) / 2
    p1 = (round(cx - w * scale / 2), round(cy - h * scale / 2))
    p2 = (round(cx + w * scale / 2), round(cy + h * scale / 2))
    out = image.copy()
    cv2.rectangle(out, p1, p2, (0, 200, 0), 2, cv2.LINE_AA)
    return out


def display_tiles(crop: np.ndarray, box: Sequence[float], chains: Mapping[str, object]) -> list[tuple]:
    """The labelled tiles of one sequence's strip: the raw crop, the raw crop brightened when it is dark,
    then each stage output of each run (cumulative: ``+dce``, ``+dce+cgd``; a run name's mode suffix
    kept), each once, dark ones brightened (the label gives the gain); the target outlined in each."""
    from nighttrack.stage_tiles import stage_crops

    tiles = [("raw", outline_target(crop, box))]
    bright, gain = brighten_for_display(crop)
    if gain > 1.0:
        tiles.append((f"raw x{gain:.1f}", outline_target(bright, box)))
    seen = set()
    for name, chain in chains.items():
        _, _, suffix = split_run_name(name)
        path = ""
        for stage, image in stage_crops(crop, chain)[1:]:
            path += f"+{stage}"
            label = path + suffix
            if label in seen:
                continue
            seen.add(label)
            shown, g = brighten_for_display(image)
            tiles.append((label + (f" x{g:.1f}" if g > 1.0 else ""), outline_target(shown, box)))
    return tiles


def recompute_thumbnails(
    results_root: str | os.PathLike,
    benchmark: Benchmark,
    trackers: Iterable[str],
    side: int = THUMB_SIDE,
) -> dict[str, list[Strip]]:
    """Per sequence, one strip (:func:`display_tiles`): the raw search crop and each run's stage outputs,
    recomputed on the first frame with a valid box: the search crop around that ground-truth box (pysot
    geometry) run through each chain rebuilt from the run's ``manifest.json``. With no run having stages,
    the raw crop alone. Runs whose chain cannot be rebuilt are left out with a warning; unreadable frames
    too."""
    from nighttrack.errors import NightTrackError
    from nighttrack.results import tracker_dir
    from nighttrack.stage_tiles import compose_strip, search_crop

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
        box = seq.groundtruth[index]
        try:
            crop = search_crop(seq.frame(index), box)
        except (NightTrackError, OSError) as exc:
            log.warning("thumbnails: %s frame %d unreadable (%s)", seq.name, index, exc)
            continue
        title = "raw and after each run's stages" if chains else "raw"
        out[seq.name] = [Strip(title, compose_strip(display_tiles(crop, box, chains), side))]
    return out
