"""``nighttrack study light``: tracking scores against the light level, the same scenes at every level.

SynthDark renders the same scenes, motion and cameras at another light level with the same seed; only
exposure, gain and noise change. ``study light`` generates (or reuses from ``--data``) one benchmark per
level, runs the raw tracker, the enhanced tracker and the enhanced + denoised tracker on each (results
resumable), and writes a table (AUC and P@20 per chain, Δ % of the denoised chain over the enhanced one
with its 95 % paired bootstrap interval over sequences) as text and JSON, and one plot of AUC and P@20
against the light level: where denoising starts to pay.
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .chain_options import add_chain_arguments, run_spec
from .run_options import (
    add_bootstrap_arguments,
    add_run_arguments,
    check_bootstrap_arguments,
    run_on_benchmark,
)

#: Size (inches) of the light-level figure: two plots side by side.
LIGHT_FIGSIZE = (12.0, 4.5)

HELP = (
    "studies on SynthDark: 'study light' (AUC and P@20 against the light level, raw / enhanced / "
    "denoised), 'study headroom' (what any denoiser could give, split into its parts)"
)
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP

log = logging.getLogger(__name__)

#: Default light levels: 6 log-spaced fractions of daylight from dusk (0.1) to the darkest (0.002).
BRIGHTEST, DARKEST, DEFAULT_COUNT = 0.1, 0.002, 6
#: Chains of the study: key, label (``{enhancer}`` / ``{denoiser}`` filled in).
CHAINS = (("raw", "raw night"), ("enhanced", "+ {enhancer}"), ("denoised", "+ {enhancer} + {denoiser}"))
#: Scores of the study: key in the rows -> (TrackerEval attribute, label).
SCORES = {"auc": ("success_auc", "AUC"), "p20": ("precision_20", "P@20")}


def default_levels(
    count: int = DEFAULT_COUNT, brightest: float = BRIGHTEST, darkest: float = DARKEST
) -> list[float]:
    """``count`` log-spaced light levels (fractions of daylight) from ``brightest`` down to ``darkest``,
    rounded to 2 significant digits, e.g. ``[0.1, 0.046, 0.021, 0.0096, 0.0044, 0.002]``."""
    if count < 2:
        return [brightest]
    ratio = math.log(darkest / brightest) / (count - 1)
    return [float(f"{brightest * math.exp(ratio * i):.2g}") for i in range(count)]


def check_levels(levels: list[float]) -> list[float]:
    """Distinct levels in (0, 1], sorted brightest first.

    Raises:
        InputContractError: a level outside (0, 1] or a repeated one.
    """
    from nighttrack.errors import InputContractError

    bad = [v for v in levels if not 0.0 < v <= 1.0]
    if bad or not levels:
        raise InputContractError(f"--levels: expected fractions of daylight in (0, 1], got {levels}")
    if len(set(levels)) != len(levels):
        raise InputContractError(f"--levels: repeated light level in {levels}")
    return sorted(levels, reverse=True)


def parse_size(text: str | None) -> tuple[int, int] | None:
    """``"320x180"`` -> ``(320, 180)`` (even sides >= 16 px), ``None`` -> ``None``."""
    from nighttrack.errors import InputContractError

    if not text:
        return None
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputContractError(f"--size: expected WIDTHxHEIGHT such as 640x360, got {text!r}") from None
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise InputContractError(f"--size: expected even sides of at least 16 pixels, got {text!r}")
    return width, height


@dataclass(frozen=True)
class Scenes:
    """What fixes the scenes of the study (everything but the light level)."""

    preset: str = "mini"
    sequences: int | None = None
    frames: int | None = None
    seed: int = 0
    size: tuple[int, int] | None = None

    @property
    def tag(self) -> str:
        """``synthdark-mini-s0[-n12][-f150][-320x180]``: the scenes without the light level."""
        parts = [f"synthdark-{self.preset}", f"s{self.seed}"]
        parts += [f"n{self.sequences}"] if self.sequences is not None else []
        parts += [f"f{self.frames}"] if self.frames is not None else []
        parts += [f"{self.size[0]}x{self.size[1]}"] if self.size else []
        return "-".join(parts)

    def level_name(self, light: float) -> str:
        """Folder and benchmark name of one level, e.g. ``synthdark-mini-s0-n12-f150-light0.021-v8``
        (the generator version is part of it, so results of other frames never mix)."""
        from nighttrack.synthdark.cache import GENERATOR_VERSION

        return f"{self.tag}-light{light:g}-v{GENERATOR_VERSION}"


def ensure_level(data: Path, scenes: Scenes, light: float, workers: int = 1) -> tuple[Path, float | None]:
    """The benchmark folder of one light level under ``data``, generated unless it is there.

    Returns:
        ``(folder, seconds)``: ``seconds`` spent generating it, ``None`` when reused.
    """
    from nighttrack.synthdark import generate_benchmark
    from nighttrack.synthdark.cache import MANIFEST

    folder = Path(data) / scenes.level_name(light)
    if (folder / MANIFEST).is_file():
        log.info("light %g: reusing %s", light, folder)
        return folder, None
    start = time.perf_counter()
    generate_benchmark(
        folder, preset=scenes.preset, sequences=scenes.sequences, frames=scenes.frames, light=light,
        seed=scenes.seed, workers=workers, overwrite=folder.exists(), size=scenes.size,
    )  # fmt: skip
    seconds = time.perf_counter() - start
    log.info("light %g: generated %s in %.1f s", light, folder, seconds)
    return folder, seconds


def study_specs(spec) -> list[tuple[str, str, Any]]:
    """``(key, label, spec)`` of the three chains from the full chain ``spec`` (enhancer and denoiser set).

    Raises:
        InputContractError: the chain lacks an enhancer or a denoiser.
    """
    from nighttrack.errors import InputContractError

    if spec.enhancer == "none" or spec.denoiser == "none":
        raise InputContractError(
            f"study light: needs an enhancer and a denoiser, got --enhancer {spec.enhancer} "
            f"--denoiser {spec.denoiser}"
        )
    specs = {
        "raw": spec.replace(enhancer="none", denoiser="none"),
        "enhanced": spec.replace(denoiser="none"),
        "denoised": spec,
    }
    return [
        (k, label.format(enhancer=spec.enhancer, denoiser=spec.denoiser), specs[k]) for k, label in CHAINS
    ]


def study_rows(
    levels: list[float], evals: dict[float, dict[str, Any]], resamples: int = 10_000, seed: int = 0
) -> list[dict]:
    """One row per light level from the scores (``evals[light][chain key]``: a TrackerEval).

    Each row: ``light`` (fraction of daylight), ``benchmark``, per chain key ``{"auc", "p20"}`` (full
    precision), ``gain`` per score: Δ % of ``denoised`` over ``enhanced`` from the full-precision means
    with its paired bootstrap interval (:meth:`PairedBootstrap.to_dict`; bounds ``None`` with
    ``resamples=0``), and ``sequences``: per chain per sequence ``auc`` and ``p20``.
    """
    from nighttrack.bootstrap import paired_bootstrap

    rows = []
    for light in levels:
        ev = evals[light]
        per_seq = {k: e.sequence_scores() for k, e in ev.items()}
        row: dict = {"light": light, "benchmark": next(iter(ev.values())).benchmark}
        for key, e in ev.items():
            row[key] = {s: getattr(e, attr) for s, (attr, _) in SCORES.items()}
        row["gain"] = {
            s: paired_bootstrap(
                {n: v[attr] for n, v in per_seq["enhanced"].items()},
                {n: v[attr] for n, v in per_seq["denoised"].items()},
                resamples, seed, what=f"{attr} at light {light:g}",
            ).to_dict()
            for s, (attr, _) in SCORES.items()
        }  # fmt: skip
        row["sequences"] = {
            k: {n: {s: v[attr] for s, (attr, _) in SCORES.items()} for n, v in seqs.items()}
            for k, seqs in per_seq.items()
        }
        rows.append(row)
    return rows


def _gain_cell(gain: dict) -> str:
    from nighttrack.bootstrap import record_cell_text

    return record_cell_text(gain, decimals=2)


def format_study_table(rows: list[dict], labels: dict[str, str], title: str) -> str:
    """Text table: light, AUC and P@20 per chain (3 decimals), Δ % of the denoised chain (2) [CI (1)]."""
    from nighttrack.tables import text_table

    keys = [k for k, _ in CHAINS]
    ci = any(r["gain"]["auc"].get("low") is not None for r in rows)
    headers = ["Light"]
    for _, score in SCORES.values():
        headers += [f"{score} {labels[k]}" for k in keys]
        headers.append(f"Δ{score} %" + (" [95% CI]" if ci else ""))
    body = []
    for r in rows:
        cells = [f"{r['light']:g}"]
        for s in SCORES:
            cells += [f"{r[k][s]:.3f}" for k in keys]
            cells.append(_gain_cell(r["gain"][s]))
        body.append(cells)
    return text_table(headers, body, title=title)


def plot_light_study(rows: list[dict], labels: dict[str, str], out_stem: Path, title: str = "") -> list[Path]:
    """One figure, two panels (AUC, P@20) against the light level (log x, dusk on the left, darker to the
    right, ticks at the levels), one line per chain (raw dashed). Files ``<out_stem>.{png,pdf}``."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    from nighttrack.reports.plots import save_figure

    colours = colormaps["tab10"].colors
    lights = [r["light"] for r in rows]
    fig = Figure(figsize=LIGHT_FIGSIZE)
    FigureCanvasAgg(fig)
    for i, (s, (_, score)) in enumerate(SCORES.items()):
        ax = fig.add_subplot(1, 2, i + 1)
        for j, (key, _) in enumerate(CHAINS):
            style = "--" if key == "raw" else "-"
            ax.plot(lights, [r[key][s] for r in rows], marker="o", linestyle=style, linewidth=2,
                    color=colours[j % len(colours)], label=labels[key])  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlim(max(lights) * 1.25, min(lights) / 1.25)  # dusk on the left, darker to the right
        ax.set_xticks(lights, [f"{v:g}" for v in lights])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("Light level (fraction of daylight, log scale; darker to the right)")
        ax.set_ylabel(score)
        ax.set_ylim(0.0, min(1.0, max(max(r[k][s] for k, _ in CHAINS) for r in rows)) + 0.05)
        ax.set_title(f"{score} against the light level")
        ax.grid(visible=True, which="major", alpha=0.4)
        ax.legend(loc="lower left", fontsize="small")
    if title:
        fig.suptitle(title)
    return save_figure(fig, out_stem)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="study", metavar="STUDY", required=True)
    p = sub.add_parser("light", help="AUC and P@20 against the light level (raw, + enhancer, + denoiser)",
                       description=DESCRIPTION)  # fmt: skip
    add_chain_arguments(p)
    p.set_defaults(enhancer="dce", denoiser="cgd")
    g = p.add_argument_group("scenes")
    g.add_argument("--levels", nargs="+", type=float, default=None, metavar="L",
                   help="light levels, fractions of daylight (default 6 from 0.1 to 0.002)")  # fmt: skip
    g.add_argument("--scene-preset", default="mini", help="SynthDark preset: mini (default) or full")
    g.add_argument("--sequences", type=int, default=None, help="sequences per level (default: the preset's)")
    g.add_argument("--frames", type=int, default=None, help="frames per sequence (default: the preset's)")
    g.add_argument("--size", default=None, help="frame size WIDTHxHEIGHT (default: the preset's)")
    g.add_argument("--seed", type=int, default=0, help="scene seed, the same at every level (default 0)")
    g.add_argument("--data", type=Path, default=None,
                   help="generated levels (default $NIGHTTRACK_HOME/benchmarks/light-study)")  # fmt: skip
    r = add_run_arguments(p, seed_flag="--run-seed", sequences=False, report=False,
                          workers_help="worker processes, also for generating (default 2)")  # fmt: skip
    r.add_argument(
        "--out", type=Path, default=None, help="table/plot folder (default <results>/light_study/...)"
    )
    add_bootstrap_arguments(r)
    p.set_defaults(_study_run=run_light)
    from . import study_headroom

    h = sub.add_parser("headroom", help=study_headroom.HELP, description=study_headroom.DESCRIPTION)
    study_headroom.add_arguments(h)
    h.set_defaults(_study_run=study_headroom.run)


def run(args: argparse.Namespace) -> int:
    return int(args._study_run(args) or 0)


def run_light(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.benchmarks import evaluate_tracker, load_benchmark
    from nighttrack.io import atomic_write_json, atomic_write_text

    check_bootstrap_arguments(args)
    levels = check_levels(args.levels if args.levels else default_levels())
    scenes = Scenes(args.scene_preset, args.sequences, args.frames, args.seed, parse_size(args.size))
    torch.set_num_threads(max(1, args.threads))
    spec = run_spec(args)
    first = spec.build_tracker()  # bad names and weights fail here, before any rendering
    spec = spec.resolved()
    chains = study_specs(spec)
    trackers = {key: first if key == "denoised" else chain.build_tracker() for key, _, chain in chains}
    labels = {key: label for key, label, _ in chains}
    if args.data is None:
        from nighttrack.weights import nighttrack_home

        args.data = nighttrack_home() / "benchmarks" / "light-study"
    run_args = argparse.Namespace(**{**vars(args), "seed": args.run_seed})
    failed, evals, generation = 0, {}, {}
    for light in levels:
        folder, seconds = ensure_level(args.data, scenes, light, max(1, args.workers))
        generation[light] = seconds
        benchmark = load_benchmark(folder)
        for key, _label, chain in chains:
            summary = run_on_benchmark(chain, benchmark, run_args, chain.run_name, trackers[key])
            print(f"light {light:g}: {summary.text()}")
            failed += len(summary.failed)
        if not failed:
            evals[light] = {key: evaluate_tracker(benchmark, args.results, chain.run_name, args.rule)
                            for key, _, chain in chains}  # fmt: skip
    if failed:
        print(f"{failed} sequences failed; fix them and rerun (finished sequences are kept)")
        return 1
    rows = study_rows(levels, evals, args.bootstrap, args.bootstrap_seed)
    n_seq = len(next(iter(evals[levels[0]].values())).sequences)
    title = (
        f"Light study: {spec.run_name} on SynthDark {scenes.preset} (seed {scenes.seed}, {n_seq} seq.), "
        f"rule {args.rule}; Δ = {labels['denoised']} over {labels['enhanced']}"
        + (f", 95% paired bootstrap CI over sequences ({args.bootstrap} resamples)" if args.bootstrap else "")
    )
    out = args.out or args.results / "light_study" / f"{scenes.tag}_{spec.run_name}"
    made = [f"{light:g}: {generation[light]:.1f} s" for light in levels if generation[light] is not None]
    text = (
        format_study_table(rows, labels, title)
        + "\n"
        + (f"generated in {args.data}: " + ", ".join(made) if made else f"all levels reused from {args.data}")
    )
    record = {
        "run": spec.run_name,
        "chains": {key: {"label": label, "run": chain.run_name} for key, label, chain in chains},
        "scenes": {
            "preset": scenes.preset,
            "seed": scenes.seed,
            "sequences": scenes.sequences,
            "frames": scenes.frames,
            "size": list(scenes.size) if scenes.size else None,
        },  # fmt: skip
        "levels": levels,
        "generation_s": {f"{light:g}": generation[light] for light in levels},
        "rule": args.rule,
        "bootstrap": {"resamples": args.bootstrap, "seed": args.bootstrap_seed, "level": 0.95},
        "rows": rows,
    }
    files = [atomic_write_text(out / "light_study.txt", text + "\n"),
             atomic_write_json(out / "light_study.json", record)]  # fmt: skip
    if not args.no_plots:
        files += plot_light_study(rows, labels, out / "light_study", title=f"{spec.run_name}")
    print()
    print(text)
    for path in files:
        print(f"wrote {path}")
    return 0
