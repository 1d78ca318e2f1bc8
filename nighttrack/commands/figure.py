"""``nighttrack figure rainbow|cle|denoisers|heatmap|readme|strip``: the CGDenoiser paper's figures from
our results, the README's, and a strip of trackers' boxes on footage without annotations.

* ``rainbow`` (Fig. 2): success against precision for every run found in the ``--results`` folders
  (any mix of them), an arrow from each run without the denoiser to the same run with it, Δ% labels.
* ``cle`` (Figs. 1 and 12): the centre location error over one sequence for several runs, the 20 px
  threshold dotted, the frames where a run has lost the target shaded.
* ``denoisers`` (the speed figure): each denoiser's speed from ``nighttrack bench --json`` files
  against the precision its run reaches.
* ``heatmap`` (Fig. 6): the search crop with the tracker's response overlaid at some frames, for the
  tracker alone, with the enhancer and with the enhancer and the denoiser (runs the chains).
* ``readme`` (the README figure): the success plot of the runs found beside the search region of one
  frame through the chain's stages.
* ``strip``: each tracker's box on a strip of frames of one image folder or video, one strip per chain
  (runs the trackers; :mod:`.figure_strip`), for footage without annotations.

Each but ``strip`` writes ``--out`` as PNG and PDF (one paper column wide) and prints the numbers it
drew; ``strip`` writes JPEG strips and the boxes into the folder ``--out``.

A run is a results folder ``<results>/<benchmark>/<run>/``. What it is (tracker, enhancer, denoiser,
their weights and options) is read from its ``manifest.json`` when there is one, else from its name
``<tracker>[+<enhancer>][+<denoiser>][_modes]`` (a last stage that is a registered denoiser is the
denoiser). Two runs form a without/with-denoiser pair when everything but the denoiser is the same.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .chain_options import add_benchmark_argument, add_chain_arguments, load_benchmark_arg, run_spec
from .names import add_rule_argument

HELP = (
    "the paper's figures: rainbow (Fig. 2), cle (Figs. 1, 12), denoisers (speed), heatmap (Fig. 6), readme; "
    "strip (trackers' boxes on unannotated frames)"
)
DESCRIPTION = __doc__.split("\n\n")[0] if __doc__ else HELP

log = logging.getLogger(__name__)

#: Image formats written for every figure.
FORMATS = ("png", "pdf")


def _results_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--results", required=True, nargs="+", type=Path, metavar="DIR",
        help="results roots (pysot layout) or benchmark results folders; several are merged",
    )  # fmt: skip
    p.add_argument("--benchmark", required=True, help="benchmark folder, JSON index or registered name")
    p.add_argument(
        "--runs", nargs="+", default=None, metavar="NAME",
        help="only these runs (their labels, as printed; default: every run found)",
    )  # fmt: skip
    add_rule_argument(p)
    p.add_argument("--skip-bad", action="store_true", help="skip malformed sequences with a warning")


def _out_argument(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "--out", type=Path, default=Path(default),
        help=f"output file, with or without .png / .pdf: both are written (default {default})",
    )  # fmt: skip
    p.add_argument("--title", default=None, help="figure title (default: what and where)")
    p.add_argument("--dpi", type=int, default=150, help="PNG resolution in dots per inch (default 150)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="figure", metavar="FIGURE", required=True)
    r = sub.add_parser(
        "rainbow", help="Fig. 2: success vs precision, arrows from without to with the denoiser"
    )
    _results_arguments(r)
    _out_argument(r, "figures/rainbow")
    r.set_defaults(_figure_run=run_rainbow)
    c = sub.add_parser("cle", help="Figs. 1, 12: centre location error over one sequence, lost frames shaded")
    _results_arguments(c)
    c.add_argument("--sequence", required=True, help="the sequence")
    c.add_argument(
        "--lost-cle", type=float, default=None, metavar="PX",
        help="lost: IoU 0 or a CLE above this (default 50 px, the end of the precision plot)",
    )  # fmt: skip
    c.add_argument("--ymax", type=float, default=None, help="y limit in px (default: the data's)")
    _out_argument(c, "figures/cle")
    c.set_defaults(_figure_run=run_cle)
    d = sub.add_parser(
        "denoisers", help="the speed figure: denoiser fps (bench JSON) vs the precision it gives"
    )
    _results_arguments(d)
    d.add_argument(
        "--bench", required=True, nargs="+", type=Path, metavar="JSON",
        help="`nighttrack bench --json` files (or lists of them, or {stage: {search_ms: ms}} objects)",
    )  # fmt: skip
    _out_argument(d, "figures/denoisers")
    d.set_defaults(_figure_run=run_denoisers)
    h = sub.add_parser(
        "heatmap", help="Fig. 6: the response map on the search crop: raw, + enhancer, + denoiser"
    )
    add_chain_arguments(h)
    add_benchmark_argument(h)
    h.add_argument("--sequence", required=True, help="the sequence")
    h.add_argument(
        "--frame", required=True, nargs="+", type=int, metavar="N",
        help="frame indices (0-based, >= 1: the response of a tracking step), one row each",
    )  # fmt: skip
    h.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    _out_argument(h, "figures/heatmap")
    h.set_defaults(_figure_run=run_heatmap)
    from . import figure_readme

    m = sub.add_parser(
        "readme", help="the README figure: success plot of runs + the chain's stages on one crop"
    )
    figure_readme.add_arguments(m)
    _out_argument(m, "figures/nighttrack")
    m.set_defaults(_figure_run=run_readme)
    from . import figure_strip

    s = sub.add_parser(
        "strip", help="each tracker's box on a strip of frames of one folder or video, one strip per chain"
    )
    figure_strip.add_arguments(s)
    s.set_defaults(_figure_run=figure_strip.run)


def run(args: argparse.Namespace) -> int:
    return int(args._figure_run(args) or 0)


# -- runs: found in results folders, named by their manifests -------------------------------------------
@dataclass(frozen=True)
class Run:
    """One results folder and what it is.

    Attributes:
        label: unique display name (the folder's name; ``name @root`` when several roots hold one).
        root: the results root it was found under; ``name``: its folder name.
        run_name: the chain's run name (the manifest's, else the folder's name).
        tracker, enhancer, denoiser: identities (name with non-default weights / options).
        denoiser_name: the registered denoiser name (``none`` without one; a bench JSON's stage key).
        base_key: what a without-denoiser run shares with it (tracker, enhancer, modes).
    """

    label: str
    root: Path
    name: str
    run_name: str
    tracker: str
    enhancer: str
    denoiser: str
    denoiser_name: str
    base_key: tuple


def _decorated(
    name: str, options: dict | None = None, weights: str | None = None, preset: str | None = None
) -> str:
    text = name
    parts = [f"{k}={v}" for k, v in sorted((options or {}).items())]
    if preset:
        parts.insert(0, f"preset={preset}")
    if parts:
        text += f" ({', '.join(parts)})"
    if weights:
        text += f" [{Path(str(weights)).name}]"
    return text


def _modes_of_name(suffix: str) -> str:
    """The name modes that change every run's numbers (``_bf16``, ``_bgr``, ``_ort``); the stage order is
    left out: it matters only with two stages, so the without-denoiser run has none."""
    return "".join(f"_{m}" for m in suffix.split("_") if m and m != "official-order")


def identify(name: str, record: dict[str, Any] | None) -> tuple[str, str, str, str, str, tuple]:
    """``(run_name, tracker, enhancer, denoiser, denoiser_name, base_key)`` of a run folder ``name``
    from its manifest ``record`` (the ``chain`` object), or from the name alone without one."""
    from nighttrack.reports.html import split_run_name

    if record is not None:
        variant = record.get("tracker_variant") or record.get("variant")
        tracker = _decorated(
            f"{record['tracker']}-{variant}" if variant else record["tracker"],
            record.get("tracker_options"), record.get("tracker_weights"), record.get("preset"),
        )  # fmt: skip
        enhancer = _decorated(record.get("enhancer", "none"), record.get("enhancer_options"),
                              record.get("enhancer_weights"))  # fmt: skip
        den_name = record.get("denoiser", "none")
        denoiser = _decorated(den_name, record.get("denoiser_options"), record.get("denoiser_weights"))
        modes = "".join(
            m for m, on in ((f"_{record.get('precision')}", record.get("precision") not in (None, "fp32")),
                            ("_bgr", record.get("channel_order") == "bgr"),
                            ("_ort", record.get("backend") == "onnxruntime")) if on
        )  # fmt: skip
        run_name = record.get("run_name") or name
        return run_name, tracker, enhancer, denoiser, den_name, (tracker, enhancer, modes)
    from nighttrack.denoisers import list_denoisers

    head, stages, suffix = split_run_name(name)
    den_name = stages[-1] if stages and stages[-1] in set(list_denoisers()) else "none"
    enhancers = stages[:-1] if den_name != "none" else stages
    enhancer = "+".join(enhancers) or "none"
    return name, head, enhancer, den_name, den_name, (head, enhancer, _modes_of_name(suffix))


def _labels(found: list[tuple[Path, str]]) -> list[str]:
    """Folder names, made unique by the shortest tail of their root's path that tells them apart."""
    names = [n for _, n in found]
    out = []
    for root, name in found:
        if names.count(name) == 1:
            out.append(name)
            continue
        others = [r for r, n in found if n == name and r != root]
        parts = root.resolve().parts
        k = 1
        while k < len(parts) and any(o.resolve().parts[-k:] == parts[-k:] for o in others):
            k += 1
        out.append(f"{name} @{'/'.join(parts[-k:])}")
    return out


def find_runs(results: list[Path], benchmark_name: str, only: list[str] | None = None) -> list[Run]:
    """Every run folder under each results root (in order), identified; ``only`` keeps those labels.

    Raises:
        MissingDataError: a results root that does not exist or holds no run.
        UnknownNameError: an ``only`` label that is not found.
    """
    from nighttrack.errors import UnknownNameError
    from nighttrack.manifest import read_manifest
    from nighttrack.results import list_trackers, tracker_dir

    roots = list({Path(r).resolve(): Path(r) for r in results}.values())  # a root given twice counts once
    found = [(root, name) for root in roots for name in list_trackers(root, benchmark_name)]
    runs = []
    for (root, name), label in zip(found, _labels(found)):
        record = read_manifest(tracker_dir(root, benchmark_name, name))
        runs.append(Run(label, root, name, *identify(name, record)))
    if only:
        by_label = {r.label: r for r in runs}
        for name in only:
            if name not in by_label:
                raise UnknownNameError("run (--runs)", name, by_label)
        runs = [by_label[name] for name in dict.fromkeys(only)]
    return runs


def _scores(runs: list[Run], benchmark, args: argparse.Namespace):
    """``RunScore`` per run (the OPE scores under ``--rule``)."""
    from nighttrack.benchmarks import evaluate_tracker
    from nighttrack.reports.figures import RunScore

    out = []
    for r in runs:
        ev = evaluate_tracker(benchmark, r.root, r.name, args.rule, skip_bad=args.skip_bad)
        out.append(
            RunScore(r.label, r.tracker, r.enhancer, r.denoiser, r.base_key, ev.precision_20, ev.success_auc)
        )
    return out


def save(fig, args: argparse.Namespace) -> list[Path]:
    """Write ``fig`` as ``<out>.png`` (at ``--dpi``) and ``<out>.pdf`` (``--out`` with or without either
    suffix)."""
    from nighttrack.errors import InputContractError
    from nighttrack.reports.plots import save_figure

    if args.dpi < 20:
        raise InputContractError(f"--dpi {args.dpi}: expected at least 20")
    out = args.out
    stem = out.with_suffix("") if out.suffix.lower() in (".png", ".pdf") else out
    written = save_figure(fig, stem, FORMATS, dpi=args.dpi)
    for path in written:
        print(f"wrote {path}")
    return written


# -- rainbow ---------------------------------------------------------------------------------------
def run_rainbow(args: argparse.Namespace) -> int:
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.reports.figures import rainbow_arrows, rainbow_figure

    benchmark = load_benchmark(args.benchmark, skip_bad=args.skip_bad)
    scores = _scores(find_runs(args.results, benchmark.name, args.runs), benchmark, args)
    arrows = rainbow_arrows(scores)
    print(
        f"{len(scores)} runs on {benchmark.name} (rule {args.rule}), "
        f"{len(arrows)} without/with-denoiser pairs"
    )
    for s in scores:
        print(f"  {s.label:<44} P@20 {s.precision_20:.3f}  AUC {s.success_auc:.3f}")
    for a in arrows:
        print(f"  {a.base.label} -> {a.run.label}: {a.label}")
    title = args.title if args.title is not None else f"with and without the denoiser on {benchmark.name}"
    save(rainbow_figure(scores, title), args)
    return 0


# -- cle -------------------------------------------------------------------------------------------
def run_cle(args: argparse.Namespace) -> int:
    import numpy as np

    from nighttrack.benchmarks import load_benchmark
    from nighttrack.benchmarks.evaluation import match_length
    from nighttrack.reports.figures import LOST_CLE, CLESeries, cle_figure, cle_series, lost_frames
    from nighttrack.results import read_results, tracker_dir

    benchmark = load_benchmark(args.benchmark, skip_bad=args.skip_bad)
    seq = benchmark[args.sequence]
    max_cle = LOST_CLE if args.lost_cle is None else args.lost_cle
    series = []
    for r in find_runs(args.results, benchmark.name, args.runs):
        path = tracker_dir(r.root, benchmark.name, r.name) / f"{seq.name}.txt"
        if not path.is_file():
            from nighttrack.errors import MissingDataError

            raise MissingDataError(f"{path}: no results for sequence '{seq.name}' in run {r.label}")
        pred = match_length(read_results(path), len(seq.groundtruth), source=str(path))
        cle, lost = cle_series(seq.groundtruth, pred), lost_frames(seq.groundtruth, pred, max_cle)
        series.append(CLESeries(r.label, cle, lost))
        tracked = cle[~lost & np.isfinite(cle)]
        mean = float(tracked.mean()) if len(tracked) else float("nan")
        print(f"  {r.label:<44} lost {int(lost.sum())}/{len(lost)} frames, mean CLE {mean:.2f} px elsewhere")
    title = args.title or seq.name
    save(cle_figure(series, title, ymax=args.ymax), args)
    return 0


# -- denoisers -------------------------------------------------------------------------------------
def read_bench(path: Path) -> list[tuple[str | None, dict[str, float]]]:
    """Denoiser timings in a JSON file: ``[(run name or None, {stage name: ms per search crop})]``.

    Accepted shapes: one ``nighttrack bench --json`` object (``run_name`` and ``stages``: stage name ->
    ``{"search_ms": ...}``); a list of such objects; or such a ``stages`` object on its own (run name
    ``None``: its stages are matched to runs by their denoiser's name).

    Raises:
        MissingDataError: no such file. DataFormatError: not JSON, or another shape (names the file).
    """
    import json

    from nighttrack.errors import DataFormatError, MissingDataError
    from nighttrack.io import read_input_text

    if not path.exists():
        raise MissingDataError(f"{path}: bench JSON not found (--bench)")
    text = read_input_text(path, "bench JSON")
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise DataFormatError(f"{path}: not JSON ({exc})") from None
    shape = ("expected a `nighttrack bench --json` object (run_name, stages: {name: {search_ms}}), a list of "
             "them, or a {stage: {search_ms: ms}} object")  # fmt: skip

    def stages(obj: Any, where: str) -> dict[str, float]:
        if not isinstance(obj, dict) or not obj:
            raise DataFormatError(f"{path}: {where}: {shape}")
        out = {}
        for name, row in obj.items():
            ms = row.get("search_ms") if isinstance(row, dict) else None
            if isinstance(ms, bool) or not isinstance(ms, (int, float)) or not ms > 0:
                raise DataFormatError(f"{path}: {where}['{name}']: no positive search_ms; {shape}")
            out[str(name)] = float(ms)
        return out

    def entry(obj: Any, where: str) -> tuple[str | None, dict[str, float]]:
        if isinstance(obj, dict) and "stages" in obj:
            if not isinstance(obj.get("run_name"), str):
                raise DataFormatError(f"{path}: {where}: a bench object without a run_name; {shape}")
            return obj["run_name"], stages(obj["stages"], f"{where}stages")
        return None, stages(obj, where or "top level")

    if isinstance(data, list):
        if not data:
            raise DataFormatError(f"{path}: an empty list; {shape}")
        return [entry(obj, f"[{i}].") for i, obj in enumerate(data)]
    return [entry(data, "")]


def _bench_points(runs: list[Run], bench: list[Path]) -> list[tuple[Run, float]]:
    """``(run, ms per search crop of its denoiser)`` for every timed denoiser (see :func:`read_bench`)."""
    from nighttrack.errors import DataFormatError, InputContractError, MissingDataError

    out: list[tuple[Run, float]] = []
    for path in bench:
        for run_name, timings in read_bench(path):
            if run_name is not None:
                matches = [r for r in runs if run_name in (r.run_name, r.name)]
                what = f"run {run_name}"
            else:
                matches = [r for r in runs if r.denoiser_name in timings]
                what = f"the denoisers {', '.join(timings)}"
            matches = [r for r in matches if r.denoiser_name != "none"]
            if not matches:
                labels = ", ".join(r.label for r in runs)
                raise MissingDataError(f"{path}: no results with a denoiser for {what} (runs: {labels})")
            names = [r.denoiser_name for r in matches]
            if len(set(names)) < len(names):
                labels = ", ".join(r.label for r in matches)
                raise InputContractError(
                    f"{path}: {what} matches several runs ({labels}); choose with --runs"
                )
            for r in matches:
                if r.denoiser_name not in timings:
                    raise DataFormatError(
                        f"{path}: {run_name}: no timing of the denoiser stage '{r.denoiser_name}'"
                    )
                out.append((r, timings[r.denoiser_name]))
    return out


def run_denoisers(args: argparse.Namespace) -> int:
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.reports.compare import gain_percent
    from nighttrack.reports.figures import SpeedPoint, denoisers_figure

    benchmark = load_benchmark(args.benchmark, skip_bad=args.skip_bad)
    runs = find_runs(args.results, benchmark.name, args.runs)
    timed = _bench_points(runs, args.bench)
    by_label = {s.label: s for s in _scores(runs, benchmark, args)}
    bases = {s.base_key: s for s in by_label.values() if not s.has_denoiser}
    points, base = [], None
    seen = [r.denoiser for r, _ in timed]
    for r, ms in timed:
        s = by_label[r.label]
        label = r.denoiser if seen.count(r.denoiser) == 1 else r.label
        points.append(SpeedPoint(label, 1000.0 / ms, s.precision_20, s.success_auc))
        b = bases.get(r.base_key)
        base = base or b
        gain = gain_percent(b.precision_20, s.precision_20) if b else None
        over = "" if gain is None else f"  ({gain:+.2f}% P@20 over {b.label})"
        print(f"  {label:<36} {ms:9.3f} ms/crop {1000.0 / ms:8.1f} fps  P@20 {s.precision_20:.3f}  "
              f"AUC {s.success_auc:.3f}{over}")  # fmt: skip
    title = args.title if args.title is not None else f"denoisers on {benchmark.name}"
    fig = denoisers_figure(points, base.precision_20 if base else None, base.label if base else "", title)
    save(fig, args)
    return 0


# -- heatmap ---------------------------------------------------------------------------------------
def run_heatmap(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.reports.figures import heatmap_figure

    from .figure_heatmap import chains_of, check_frames, track_panels

    torch.set_num_threads(max(1, args.threads))
    spec = run_spec(args).resolved()
    benchmark = load_benchmark_arg(args)
    seq = benchmark[args.sequence]
    frames = check_frames(args.frame, len(seq), seq.name)
    columns = []
    for title, chain_spec in chains_of(spec):
        tracked = track_panels(chain_spec, seq, frames, title)
        columns.append([panel for panel, _ in tracked])
        for n, (panel, box) in zip(frames, tracked):
            where = ",".join(f"{v:.2f}" for v in box)
            print(f"  {chain_spec.run_name:<40} frame {n:>5}: {panel.note}; box {where}")
    rows = [[col[i] for col in columns] for i in range(len(frames))]
    fig = heatmap_figure(rows, [f"{seq.name} #{n}" for n in frames])
    if args.title:
        fig.suptitle(args.title, fontsize=7)
    save(fig, args)
    return 0


# -- readme ----------------------------------------------------------------------------------------
def run_readme(args: argparse.Namespace) -> int:
    from .figure_readme import build

    save(build(args), args)
    return 0
