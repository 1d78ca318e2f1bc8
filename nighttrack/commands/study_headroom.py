"""``nighttrack study headroom BENCH``: how much any denoiser could give, split into its parts.

The chain (default: the tracker with ``dce``, no denoiser) runs on a SynthDark benchmark's night frames
and on oracle copies of them: ``clean`` (the noise-free exposure, no noise reduction, no coding),
``luma`` (its luma with the night frame's chroma), ``chroma`` (the night frame's luma with its chroma),
``coded`` (``clean`` through the sequence's block coding and storage JPEG) and ``clean-camera`` (only
the noise gone: the camera's noise reduction and coding kept). The noise-free copies are rendered into
the benchmark (``BENCH/clean``, ``BENCH/clean-camera``, as ``nighttrack data synth-clean-copy`` does)
when missing; the mixed copies go to ``<out>/frames``. The table gives AUC and P@20 per condition and
the Δ % of each over the night frames with its 95 % paired bootstrap interval over sequences.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from .chain_options import add_chain_arguments, run_spec
from .run_options import (
    add_bootstrap_arguments,
    add_run_arguments,
    check_bootstrap_arguments,
    run_on_benchmark,
)

HELP = "oracle decomposition of what a denoiser could give (clean, luma, chroma, coded, clean-camera)"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP

#: Conditions of the study: key -> label (the order of the table); ``night`` is the baseline.
CONDITIONS = {
    "night": "the stored night frames (baseline)",
    "clean": "clean/: noise-free exposure, no noise reduction, no coding",
    "luma": "its luma with the night frame's chroma",
    "chroma": "the night frame's luma with its chroma",
    "coded": "clean/ through the block coding and storage JPEG",
    "clean-camera": "clean-camera/: only the noise gone",
}
#: Scores of the table: key -> (TrackerEval attribute, label).
SCORES = {"auc": ("success_auc", "AUC"), "p20": ("precision_20", "P@20")}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("benchmark", type=Path, help="a SynthDark benchmark folder (with synthdark.json)")
    add_chain_arguments(p)
    p.set_defaults(enhancer="dce", denoiser="none")
    p.add_argument(
        "--conditions", nargs="+", default=list(CONDITIONS), choices=list(CONDITIONS), metavar="C",
        help=f"conditions to run (default all: {', '.join(CONDITIONS)}; night is always run)",
    )  # fmt: skip
    r = add_run_arguments(p, sequences=False, report=False, plots=False,
                          workers_help="worker processes, also for rendering (default 2)")  # fmt: skip
    r.add_argument(
        "--out", type=Path, default=None, help="table and frames (default <results>/headroom/BENCH)"
    )
    add_bootstrap_arguments(r)


def condition_folder(bench: Path, frames: Path, condition: str, workers: int = 1) -> Path:
    """The benchmark folder of one condition, rendered or mixed when missing (atomically: a folder
    appears only complete)."""
    from nighttrack.synthdark.generate import write_clean_copy
    from nighttrack.synthdark.oracle import write_variant

    if condition == "night":
        return bench
    if condition in ("clean", "clean-camera"):
        folder = bench / condition
        if not (folder / "data_seq").is_dir():
            write_clean_copy(bench, workers=workers, target="exposure" if condition == "clean" else "camera")
        return folder
    if not (bench / "clean" / "data_seq").is_dir():
        write_clean_copy(bench, workers=workers, target="exposure")
    folder = frames / condition
    if not (folder / "anno").is_dir():
        write_variant(bench, condition, folder)  # built beside, renamed into place when complete
    return folder


def headroom_rows(evals: dict, resamples: int, seed: int) -> list[dict]:
    """One row per condition: full-precision ``auc`` and ``p20``, and per score the Δ % over ``night``
    with its paired bootstrap interval (:meth:`PairedBootstrap.to_dict`; ``None`` for the baseline)."""
    from nighttrack.bootstrap import paired_bootstrap

    base = evals["night"].sequence_scores()
    rows = []
    for key, ev in evals.items():
        per_seq = ev.sequence_scores()
        row: dict = {"condition": key, "label": CONDITIONS[key], "benchmark": ev.benchmark}
        row |= {s: getattr(ev, attr) for s, (attr, _) in SCORES.items()}
        row["gain"] = {
            s: None if key == "night" else paired_bootstrap(
                {n: v[attr] for n, v in base.items()}, {n: v[attr] for n, v in per_seq.items()},
                resamples, seed, what=f"{attr} of {key}",
            ).to_dict()
            for s, (attr, _) in SCORES.items()
        }  # fmt: skip
        rows.append(row)
    return rows


def _cell(gain: dict | None) -> str:
    from nighttrack.bootstrap import record_cell_text

    return record_cell_text(gain, decimals=1)


def headroom_table(rows: list[dict], title: str) -> str:
    """Text table: condition, AUC, Δ AUC %, P@20, Δ P@20 % (scores 3 decimals, Δ and CI 1)."""
    from nighttrack.tables import text_table

    headers = ["condition"]
    for _, label in SCORES.values():
        headers += [label, f"Δ{label} % [95% CI]"]
    body = [[r["label"]] + [c for s in SCORES for c in (f"{r[s]:.3f}", _cell(r["gain"][s]))] for r in rows]
    return text_table(headers, body, title=title)


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.benchmarks import evaluate_tracker, load_benchmark
    from nighttrack.errors import MissingDataError
    from nighttrack.io import atomic_write_json, atomic_write_text

    bench = args.benchmark
    if not (bench / "synthdark.json").is_file():
        raise MissingDataError(
            f"{bench}/synthdark.json: not found (study headroom needs a SynthDark benchmark)"
        )
    check_bootstrap_arguments(args)
    torch.set_num_threads(max(1, args.threads))
    spec = run_spec(args)
    tracker = spec.build_tracker()  # bad names and weights fail here, before any rendering
    spec = spec.resolved()
    base = load_benchmark(bench)
    out = args.out or args.results / "headroom" / base.name
    conditions = ["night"] + [c for c in CONDITIONS if c in args.conditions and c != "night"]
    evals, failed = {}, 0
    for key in conditions:
        folder = condition_folder(bench, out / "frames", key, max(1, args.workers))
        benchmark = dataclasses.replace(
            load_benchmark(folder), name=f"{base.name}-{key}" if key != "night" else base.name
        )
        summary = run_on_benchmark(spec, benchmark, args, spec.run_name, tracker)
        print(f"{key}: {summary.text()}")
        failed += len(summary.failed)
        if not summary.failed:
            evals[key] = evaluate_tracker(benchmark, args.results, spec.run_name, args.rule)
    if failed:
        print(f"{failed} sequences failed; fix them and rerun (finished sequences are kept)")
        return 1
    rows = headroom_rows(evals, args.bootstrap, args.bootstrap_seed)
    n_seq = len(evals["night"].sequences)
    title = (
        f"Headroom: {spec.run_name} on {base.name} ({n_seq} seq.), rule {args.rule}; Δ over the night frames"
        + (f", 95% paired bootstrap CI over sequences ({args.bootstrap} resamples)" if args.bootstrap else "")
    )
    text = headroom_table(rows, title)
    record = {"run": spec.run_name, "benchmark": str(bench), "rule": args.rule,
              "bootstrap": {"resamples": args.bootstrap, "seed": args.bootstrap_seed, "level": 0.95},
              "rows": rows}  # fmt: skip
    files = [
        atomic_write_text(out / "headroom.txt", text + "\n"),
        atomic_write_json(out / "headroom.json", record),
    ]
    print()
    print(text)
    for path in files:
        print(f"wrote {path}")
    return 0
