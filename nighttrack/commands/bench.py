"""``nighttrack bench``: speed of each stage and of the whole chain on the chosen device and precision.

Measures, as medians over ``--repeats`` calls after ``--warmup`` calls: ms per template crop (127) and
per search crop (the tracker's search size, 255 or 287) for each stage and for the whole chain; ms per
tracker step with and without the chain (on frames of a real sequence, preloaded); and the end-to-end fps
of the runner on that sequence (frame reading included). The share of each stage is its search-crop time
over the step time with the chain. ``--json`` writes everything (atomically).

A header first says what the machine can do: CPU model, capability (AVX2 / AVX-512 / AMX), torch threads,
and per precision (fp32 always; bf16, marked emulated where the CPU lacks AMX / AVX-512 BF16) the median
ms of each stage on a search crop and of the tracker step, so the user sees which ``--precision`` to use.
Emulated precisions (about 20x slower than fp32) are skipped unless ``--all-precisions``, and then timed
with a fifth of the calls and frames.

The tracker alone and the whole chain are then compared per frame, side by side in this process: passes
over the same preloaded frames, interleaved (tracker pass, chain pass, ...), each an ``init`` (the
template crop and its stages, once per sequence) and a ``track`` per frame (the search crop and its
stages); per frame the median CPU time of the process (``time.process_time``, robust to other jobs on a
shared machine) and wall time, the template's cost, the ratio chain / tracker, and the fps with 1 worker
(measured, wall) and 1 and 2 workers *projected* from the CPU time per frame (workers are independent
processes with 1 thread each on idle cores; the projection is not a measurement of 2 processes).

With ``--backend onnxruntime`` the same measurements are made for the torch backend (fp32) and for the
chain run through ONNX Runtime, in one run, and a table gives torch ms / ORT ms per stage, for the whole
chain, the tracker network, the tracker step and the end-to-end fps (> 1: ONNX Runtime is faster).
When the ``--onnx-dir`` folder holds int8 files (``nighttrack export --quantize int8``), a last table
gives per network torch fp32, ORT fp32 and ORT int8 ms per crop (interleaved), the PSNR of the int8 output
against the fp32 output on the crops of the timed sequence, and the tracker step with the chain for all
three.

``--part NAME [OPTIONS]`` times one part against its reference instead of the chain
(:mod:`nighttrack.commands.bench_parts`; ``nighttrack bench --part NAME --help`` lists its options).
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time
from pathlib import Path
from typing import Any

from nighttrack.timing import interleaved_rounds_ms, median_ms, timed_call

from .bench_parts import machine_info
from .chain_options import add_benchmark_argument, add_chain_arguments, load_benchmark_arg, run_spec
from .run_options import THREADS

HELP = "time each stage, the chain, the tracker step and the end-to-end fps (JSON output)"
#: ``--help``: what the chain timing measures, and ``--part`` (the docstring's first and last paragraphs).
DESCRIPTION = (
    " ".join(__doc__.split("\n\n")[i].replace("\n", " ").strip() for i in (1, -1)) if __doc__ else HELP
)

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .bench_parts import parts_help

    parser.add_argument(
        "--part", nargs=argparse.REMAINDER, default=None, metavar="NAME [OPTIONS]", help=parts_help()
    )
    add_chain_arguments(parser)
    add_benchmark_argument(parser)
    parser.add_argument("--sequence", default=None, help="sequence for the tracker timings (default: first)")
    parser.add_argument("--frames", type=int, default=60, help="frames of that sequence to run (default 60)")
    parser.add_argument("--repeats", type=int, default=10, help="timed calls per measurement (default 10)")
    parser.add_argument("--warmup", type=int, default=2, help="untimed calls first (default 2)")
    parser.add_argument("--template-size", type=int, default=None, help="default: the tracker's (127)")
    parser.add_argument("--search-size", type=int, default=None, help="default: the tracker's (255 or 287)")
    parser.add_argument(
        "--threads", type=int, default=THREADS, help=f"torch and OpenCV threads (default {THREADS})"
    )
    parser.add_argument("--json", type=Path, default=None, help="write the measurements to this JSON file")
    parser.add_argument(
        "--all-precisions",
        action="store_true",
        help="also time precisions emulated on this CPU (bf16 without AMX / AVX-512 BF16: ~20x slower "
        "than fp32), with fewer calls",
    )
    # what the chain timing's options default to, so that one given with --part is named, not ignored
    parser.set_defaults(
        _chain_defaults={a.dest: a.default for a in parser._actions if a.dest not in ("help", "part")}
    )


def crop_sizes(tracker: Any, template: int | None, search: int | None) -> tuple[int, int]:
    """Template and search crop sides: the options, else the tracker's params, else a frame-level
    tracker's ``stage_size`` (the side its stages work at), else 127 / 255."""
    params = getattr(tracker, "params", None)
    stage = int(getattr(getattr(tracker, "options", None), "stage_size", 0) or 0)
    t = template or int(getattr(params, "exemplar_size", stage or 127))
    s = search or int(getattr(params, "instance_size", stage or 255))
    return t, s


#: Emulated precisions are timed with this share of the calls and frames (they are ~20x slower).
EMULATED_SHARE = 5


def time_precisions(
    spec,
    frames: list,
    box,
    search: int,
    repeats: int,
    warmup: int,
    all_precisions: bool = False,
    known: dict[str, Any] | None = None,
) -> dict[str, dict[str, Any]]:
    """Per precision this machine can run: ms per search crop of each stage and ms per tracker step.

    Each value holds ``native`` (bool) and either ``stages`` (name -> ms) and ``step_ms``, or
    ``skipped`` (why: an emulated precision without ``all_precisions``). ``known`` is the main
    measurement (``precision`` resolved, ``stages``, ``step_ms``), reused for its precision.
    """
    import torch

    from nighttrack.chain import run_stage
    from nighttrack.precision import EMULATED_BF16_SLOWDOWN, autocast, precisions_for

    out: dict[str, dict[str, Any]] = {}
    crop = torch.rand(1, 3, search, search, generator=torch.Generator().manual_seed(0)).to(spec.device)
    for precision, native in precisions_for(spec.device).items():
        row: dict[str, Any] = {"native": native}
        out[precision] = row
        if known is not None and known["precision"] == precision:
            row.update(stages=dict(known["stages"]), step_ms=known["step_ms"])
            continue
        if not native and not all_precisions:
            row["skipped"] = (
                f"emulated on this CPU, about {EMULATED_BF16_SLOWDOWN:.0f}x slower than fp32; "
                "--all-precisions times it"
            )
            continue
        reps, use = repeats, frames
        if not native:  # a fifth of the work: the point is the order of magnitude
            reps = max(1, repeats // EMULATED_SHARE)
            use = frames[: max(warmup + 2, len(frames) // EMULATED_SHARE)]
        tracker = spec.replace(precision=precision).build_tracker()
        chain = getattr(tracker, "preprocess", None)
        stages = {}
        for stage in chain.search_stages if chain is not None else ():
            name = getattr(stage, "name", type(stage).__name__)
            with torch.inference_mode(), autocast(spec.device, precision):
                stages[name] = median_ms(lambda s=stage: run_stage(s, crop), reps, min(warmup, reps))
        row.update(stages=stages, step_ms=step_ms(tracker, use, box, warmup))
    return out


def time_stages(chain: Any, sizes: tuple[int, int], device: str, repeats: int, warmup: int) -> dict[str, Any]:
    """ms per template and per search crop for each search-chain stage and for the whole chain (wall:
    ``template_ms``, ``search_ms``; process CPU time: ``template_cpu_ms``, ``search_cpu_ms``).

    Each stage is timed as the chain calls it (:func:`nighttrack.chain.run_stage`: without the input
    range check the chain skips), interleaved with the whole chain on the same crop size."""
    import torch

    from nighttrack.chain import run_stage
    from nighttrack.precision import autocast
    from nighttrack.timing import interleaved_clocks_ms

    out: dict[str, Any] = {"stages": {}, "chain": None}
    if chain is None:
        return out
    gen = torch.Generator().manual_seed(0)
    crops = {
        kind: torch.rand(1, 3, s, s, generator=gen).to(device)
        for kind, s in zip(("template", "search"), sizes)
    }
    names = [getattr(stage, "name", type(stage).__name__) for stage in chain.search_stages]
    out["chain"] = {}
    for kind, crop in crops.items():
        bgr255 = crop * 255.0
        fns: dict[str | None, Any] = {
            name: (lambda s=stage, c=crop: run_stage(s, c)) for name, stage in zip(names, chain.search_stages)
        }
        fns[None] = lambda k=kind, c=bgr255: chain(c, k)  # the whole chain (None: no stage's name)
        with torch.inference_mode(), autocast(device, chain.precision):
            ms = interleaved_clocks_ms(fns, repeats, warmup, (time.perf_counter, time.process_time))
        for name in names:
            row = out["stages"].setdefault(name, {})
            row[f"{kind}_ms"], row[f"{kind}_cpu_ms"] = ms[name]
        out["chain"][f"{kind}_ms"], out["chain"][f"{kind}_cpu_ms"] = ms[None]
    return out


def step_ms(tracker: Any, frames: list, box, warmup: int) -> float:
    """Median ms of ``tracker.track`` over preloaded frames (after ``init`` on the first); the first
    ``warmup`` steps are tracked but not timed."""
    tracker.init(frames[0], box)
    steps = len(frames) - 1 - warmup
    if steps < 1:
        return float("nan")
    following = iter(frames[1:])
    return median_ms(lambda: tracker.track(next(following)), steps, warmup)


def per_frame(
    trackers: dict[str, Any],
    frames: list,
    box,
    passes: int,
    warmup: int,
    cores: int | None = None,
    gpu: bool = False,
) -> dict[str, Any]:
    """Tracker alone vs chain per frame: ``passes`` interleaved passes over ``frames`` per tracker.

    Each pass is ``init`` on the first frame then ``track`` on the others; the first ``warmup`` steps of
    each pass are not counted. Per tracker: ``template_cpu_ms`` / ``template_wall_ms`` (median ``init``),
    ``frame_cpu_ms`` / ``frame_wall_ms`` (median step), ``amortised_cpu_ms`` (the template's CPU time
    spread over the pass plus the median step), ``fps_1_measured`` (1000 / wall per frame),
    ``fps_1_projected`` and ``fps_2_projected`` (1000 / CPU per frame, times min(2, cores)). The ratios
    (second tracker over the first) go to ``ratio``: ``frame_cpu``, ``frame_wall``, ``amortised_cpu``.
    With ``gpu`` the host's CPU time is not the cost of a step: the projections use the wall time, and
    one GPU is shared by the workers, so the 2-worker projection is left out (``None``).
    """
    clocks = (time.perf_counter, time.process_time)
    samples = {n: {"init_cpu": [], "init_wall": [], "cpu": [], "wall": []} for n in trackers}
    timed_steps = len(frames) - 1 - warmup
    for _ in range(max(1, passes)):
        for name, tracker in trackers.items():  # interleaved: drifting load hits both alike
            rec = samples[name]
            _, (wall, cpu) = timed_call(lambda t=tracker: t.init(frames[0], box), clocks)
            rec["init_wall"].append(wall)
            rec["init_cpu"].append(cpu)
            if timed_steps < 1:
                continue
            following = iter(frames[1:])  # the first ``warmup`` steps are tracked, not timed
            timed = interleaved_rounds_ms(
                {0: lambda t=tracker, it=following: t.track(next(it))}, timed_steps, warmup, clocks
            )[0]
            rec["wall"] += [w for w, _ in timed]
            rec["cpu"] += [c for _, c in timed]
    workers = min(2, cores or 2)
    out: dict[str, Any] = {"passes": max(1, passes), "frames": len(frames), "gpu": gpu, "parts": {}}
    for name, rec in samples.items():
        med = {k: statistics.median(v) if v else float("nan") for k, v in rec.items()}
        steps = max(1, len(frames) - 1)
        out["parts"][name] = {
            "template_cpu_ms": med["init_cpu"],
            "template_wall_ms": med["init_wall"],
            "frame_cpu_ms": med["cpu"],
            "frame_wall_ms": med["wall"],
            "amortised_cpu_ms": med["cpu"] + med["init_cpu"] / steps,
            "fps_1_measured": 1000.0 / med["wall"],
            "fps_1_projected": 1000.0 / (med["wall"] if gpu else med["cpu"]),
            "fps_2_projected": None if gpu else workers * 1000.0 / med["cpu"],
        }
    names = list(out["parts"])
    if len(names) == 2:
        a, b = (out["parts"][n] for n in names)
        out["ratio"] = {
            key: b[f"{key}_ms"] / a[f"{key}_ms"] for key in ("frame_cpu", "frame_wall", "amortised_cpu")
        }
    return out


def torch_device_type(device: str) -> str:
    """``cpu`` or ``cuda`` for a device string."""
    import torch

    return torch.device(device).type


def measure(
    spec,
    sequence,
    frames: int,
    repeats: int,
    warmup: int,
    template: int | None,
    search: int | None,
    all_precisions: bool = False,
    precisions: bool = True,
):
    """Every measurement of ``nighttrack bench`` as a JSON-able dict (``machine`` and ``precisions``:
    the header; see :func:`machine_info` and :func:`time_precisions`; ``precisions=False`` skips the
    per-precision timings, as for the onnxruntime backend, which runs fp32 graphs)."""
    from nighttrack.loop import run_sequence
    from nighttrack.types import TrackSequence

    tracker = spec.build_tracker()
    spec = spec.resolved()
    chain = getattr(tracker, "preprocess", None)
    sizes = crop_sizes(tracker, template, search)
    result: dict[str, Any] = {
        "run_name": spec.run_name,
        "device": spec.device,
        "precision": spec.precision,
        "resolved_precision": spec.resolved_precision,
        "machine": machine_info(spec.device),
        "template_size": sizes[0],
        "search_size": sizes[1],
        "repeats": repeats,
    }
    result.update(time_stages(chain, sizes, spec.device, repeats, warmup))
    n = max(2, min(frames, len(sequence)))
    short = TrackSequence(
        sequence.name, sequence.frames[:n], sequence.groundtruth[:n], sequence.attributes, sequence.loader
    )
    loaded = [short.frame(i) for i in range(n)]
    box = short.init_box
    # an export folder holds one chain: the tracker alone under ONNX Runtime comes from the cache
    if chain is not None:
        bare = spec.replace(enhancer="none", denoiser="none", onnx_dir=None).build_tracker()
        names = ("tracker alone", f"chain ({'+'.join(chain.names('search'))})")
        passes = max(1, min(3, repeats))
        result["per_frame"] = per_frame(
            dict(zip(names, (bare, tracker))),
            loaded,
            box,
            passes,
            warmup,
            result["machine"].get("cores"),
            gpu=torch_device_type(spec.device) == "cuda",
        )
        # the two steps from the same interleaved passes, so that their ratio is not a load drift
        without, with_chain = (result["per_frame"]["parts"][n]["frame_wall_ms"] for n in names)
    else:
        with_chain = without = step_ms(tracker, loaded, box, warmup)
    result["step_ms"] = {"with_chain": with_chain, "without_chain": without}
    result["share_of_step"], result["stage_share_of_step"], result["share_basis"] = share_of_step(result)
    known = {
        "precision": spec.resolved_precision,
        "stages": {name: row["search_ms"] for name, row in result["stages"].items()},
        "step_ms": with_chain,
    }
    result["backend"] = spec.backend
    result["precisions"] = (
        time_precisions(spec, loaded, box, sizes[1], repeats, warmup, all_precisions, known)
        if precisions
        else {}
    )
    (_, times), (wall_ms,) = timed_call(lambda: run_sequence(tracker, short))
    wall = wall_ms / 1000.0
    result["end_to_end"] = {
        "sequence": sequence.name,
        "frames": n,
        "fps": n / wall,
        "tracker_fps": n / float(times.sum()),
    }
    return result


def share_of_step(r: dict[str, Any]) -> tuple[dict[str, float], dict[str, float], str]:
    """The tracker step with the chain split into parts that add up to 1: ``chain`` (the whole chain on a
    search crop, measured as one call), ``tracker`` (the step without the chain, measured) and ``other``,
    the difference (the chain's uint8 patch conversion, and timing noise: it can be a little below 0);
    then each stage's own share of the step (part of the chain's), and the basis: ``cpu`` (process CPU
    times, which other jobs on a shared machine barely change) on the CPU, ``wall`` on a GPU or without
    a chain."""
    per_frame = r.get("per_frame")
    if r.get("chain") and per_frame and not per_frame.get("gpu"):
        with_part, without_part = (per_frame["parts"][n] for n in reversed(list(per_frame["parts"])))
        step, without, key, basis = (
            with_part["frame_cpu_ms"],
            without_part["frame_cpu_ms"],
            "search_cpu_ms",
            "cpu",
        )
    else:
        step, without, key, basis = (
            r["step_ms"]["with_chain"],
            r["step_ms"]["without_chain"],
            "search_ms",
            "wall",
        )
    chain = r["chain"][key] / step if r.get("chain") else 0.0
    shares = {"chain": chain, "tracker": without / step, "other": 1.0 - chain - without / step}
    return shares, {name: row[key] / step for name, row in r["stages"].items()}, basis


def format_header(r: dict[str, Any]) -> list[str]:
    """The machine and the per-precision table: which ``--precision`` is fast here."""
    m = r["machine"]
    cores = f"{m['cores']} cores / " if m.get("cores") else ""
    lines = [
        f"CPU: {m['cpu_model']}" + (f" ({m['vendor']})" if m.get("vendor") else ""),
        f"capability: {m['capability']} (torch: {m['torch_capability']}); native bf16: "
        f"{'yes' if m['native_bf16'] else 'no (AMX or AVX-512 BF16 needed)'}; "
        f"{cores}{m['logical_cpus']} logical CPUs; torch threads: {m['torch_threads']}",
    ]
    if m.get("gpu"):
        lines.append(f"GPU: {m['gpu']}")
    rows = r.get("precisions") or {}
    names = list(next((row["stages"] for row in rows.values() if "stages" in row), {}))
    cols = [f"{name} (ms)" for name in names] + ["tracker step (ms)"]
    header = f"{'precision':<18}" + "".join(f"{c:>20}" for c in cols)
    lines += [f"search crop {r['search_size']}, median ms per precision:", header, "-" * len(header)]
    for precision, row in rows.items():
        chosen = " *" if precision == r.get("resolved_precision") else ""
        label = f"{precision} ({'native' if row['native'] else 'emulated'}){chosen}"
        if "skipped" in row:
            lines.append(f"{label:<18}  skipped: {row['skipped']}")
            continue
        values = [row["stages"].get(name, float("nan")) for name in names] + [row["step_ms"]]
        lines.append(f"{label:<18}" + "".join(f"{v:>20.3f}" for v in values))
    lines.append(f"* --precision {r['precision']} runs {r.get('resolved_precision', r['precision'])} here")
    return lines + [""]


def format_result(r: dict[str, Any]) -> str:
    """The measurements as a text table (3 decimals for ms, 1 for fps and percentages), after the
    header of :func:`format_header` when the result has one."""
    t, s = r["template_size"], r["search_size"]
    lines = format_header(r) if "machine" in r else []
    resolved = r.get("resolved_precision", r["precision"])
    mode = r["precision"] if resolved == r["precision"] else f"{r['precision']} ({resolved})"
    lines += [f"{r['run_name']} on {r['device']} {mode}, medians of {r['repeats']} calls"]
    w = 26
    header = f"{'part':<{w}}{f'template {t} (ms)':>20}{f'search {s} (ms)':>18}{'share of step':>16}"
    lines += [header, "-" * len(header)]
    share, st = r["share_of_step"], r["step_ms"]
    stage_share = r.get("stage_share_of_step", {})
    if r["chain"]:
        c = r["chain"]
        lines.append(
            f"{'whole chain (measured)':<{w}}{c['template_ms']:>20.3f}{c['search_ms']:>18.3f}"
            f"{share['chain'] * 100:>15.1f}%"
        )
        for name, row in r["stages"].items():
            part = f"({stage_share[name] * 100:.1f}%)" if name in stage_share else ""
            lines.append(f"{'  ' + name:<{w}}{row['template_ms']:>20.3f}{row['search_ms']:>18.3f}{part:>16}")
    lines.append(
        f"{'tracker without chain':<{w}}{'':>20}{st['without_chain']:>18.3f}{share['tracker'] * 100:>15.1f}%"
    )
    if r["chain"]:
        lines.append(f"{'other (the difference)':<{w}}{'':>20}{'':>18}{share['other'] * 100:>15.1f}%")
    lines.append(f"{'tracker step (measured)':<{w}}{'':>20}{st['with_chain']:>18.3f}{100.0:>15.1f}%")
    if r["chain"]:
        basis = "process CPU times" if r.get("share_basis") == "cpu" else "wall times"
        lines.append(
            f"shares of the step with the chain, from {basis}: whole chain + tracker without chain + other "
            "= 100 %; a stage's share (in brackets) is part of the chain's; stages and chain timed "
            "interleaved, as the chain calls them"
        )
    e = r["end_to_end"]
    lines.append(
        f"end to end, 1 worker: {e['frames']} frames of {e['sequence']} at {e['fps']:.1f} fps "
        f"(frames / wall s, frame reading included; tracker calls only: {e['tracker_fps']:.1f} fps)"
    )
    if r.get("per_frame"):
        lines += [""] + format_per_frame(r["per_frame"], r.get("machine", {}))
    return "\n".join(lines)


def format_per_frame(p: dict[str, Any], machine: dict[str, Any]) -> list[str]:
    """The tracker alone vs chain table of :func:`per_frame` (ms: 3 decimals; fps: 1)."""
    cpu = machine.get("gpu") or machine.get("cpu_model", "this CPU")
    lines = [
        f"tracker alone vs chain per frame on {cpu}: template once (init), search crop every frame; "
        f"{p['passes']} interleaved passes of {p['frames']} frames; CPU = process CPU time",
    ]
    header = (
        f"{'part':<26}{'template CPU':>14}{'frame CPU':>12}{'frame wall':>12}{'amortised CPU':>15}"
        f"{'fps 1w meas.':>14}{'fps 1w proj.':>14}{'fps 2w proj.':>14}"
    )
    lines += [header, "-" * len(header)]
    for name, q in p["parts"].items():
        lines.append(
            f"{name:<26}{q['template_cpu_ms']:>14.3f}{q['frame_cpu_ms']:>12.3f}{q['frame_wall_ms']:>12.3f}"
            f"{q['amortised_cpu_ms']:>15.3f}{q['fps_1_measured']:>14.1f}{q['fps_1_projected']:>14.1f}"
            + (f"{q['fps_2_projected']:>14.1f}" if q["fps_2_projected"] is not None else f"{'-':>14}")
        )
    if "ratio" in p:
        rt = p["ratio"]
        lines.append(
            f"{'ratio chain / tracker':<26}{'':>14}{rt['frame_cpu']:>11.2f}x{rt['frame_wall']:>11.2f}x"
            f"{rt['amortised_cpu']:>14.2f}x"
        )
    lines.append(
        "fps 1w meas.: 1000 / wall ms per frame in this process; proj.: 1000 / CPU ms per frame, times "
        "the workers (independent processes, 1 thread each, on idle cores; projected, not measured)"
        + ("; on a GPU from the wall time, one worker" if p.get("gpu") else "")
    )
    return lines


def compare_backends(torch_r: dict[str, Any], ort_r: dict[str, Any]) -> dict[str, Any]:
    """Per part: torch ms, ORT ms and their ratio torch / ORT (> 1: ONNX Runtime is faster); for the
    end-to-end fps the ratio is ORT fps / torch fps (the same sense)."""
    rows: dict[str, Any] = {}

    def row(name: str, a: float, b: float) -> None:
        rows[name] = {"torch_ms": a, "onnxruntime_ms": b, "ratio": a / b if b > 0 else float("nan")}

    for name, t in torch_r["stages"].items():
        o = ort_r["stages"].get(name)
        if o is not None:
            row(f"{name} template", t["template_ms"], o["template_ms"])
            row(f"{name} search", t["search_ms"], o["search_ms"])
    if torch_r["chain"] and ort_r["chain"]:
        row("chain template", torch_r["chain"]["template_ms"], ort_r["chain"]["template_ms"])
        row("chain search", torch_r["chain"]["search_ms"], ort_r["chain"]["search_ms"])
    row("tracker network", torch_r["step_ms"]["without_chain"], ort_r["step_ms"]["without_chain"])
    row("tracker step", torch_r["step_ms"]["with_chain"], ort_r["step_ms"]["with_chain"])
    ft, fo = torch_r["end_to_end"]["fps"], ort_r["end_to_end"]["fps"]
    ratio = fo / ft if ft > 0 else float("nan")
    rows["end to end fps"] = {"torch_fps": ft, "onnxruntime_fps": fo, "ratio": ratio}
    return rows


def format_comparison(rows: dict[str, Any]) -> str:
    """The torch vs ONNX Runtime table (3 decimals for ms, 2 for the ratios)."""
    header = f"{'part':<24}{'torch':>14}{'onnxruntime':>14}{'torch / ORT':>14}"
    lines = ["torch vs ONNX Runtime (ms; ratio > 1: ONNX Runtime is faster)", header, "-" * len(header)]
    for name, r in rows.items():
        if "torch_fps" in r:
            lines.append(
                f"{name:<24}{r['torch_fps']:>10.1f} fps{r['onnxruntime_fps']:>10.1f} fps{r['ratio']:>13.2f}x"
            )
        else:
            lines.append(f"{name:<24}{r['torch_ms']:>14.3f}{r['onnxruntime_ms']:>14.3f}{r['ratio']:>13.2f}x")
    return "\n".join(lines)


def int8_table(spec, sequence, frames: int, repeats: int, warmup: int) -> dict[str, Any]:
    """torch fp32, ORT fp32 and ORT int8 per network and for the chain, in this process (an export
    folder of ``--quantize int8``): per network and input size the median CPU ms per crop (process CPU
    time, robust to other jobs on a shared machine; one thread; the three calls interleaved crop by crop,
    on the crops the torch chain makes on ``sequence``: up to ``repeats``),
    the PSNR (dB) of the int8 output against the ORT fp32 output on those crops (peak: the fp32 output's
    max |value|), and per frame the median tracker step with the chain (wall; interleaved passes)."""
    import torch

    from nighttrack.onnx_common import flatten, networks_of, read_manifest, to_numpy
    from nighttrack.onnx_quantize import psnr_db, record_crops
    from nighttrack.ort_runtime import OrtNetwork

    torch_spec = spec.replace(backend="torch", onnx_dir=None, precision="fp32")
    tracker = torch_spec.build_tracker()
    manifest = read_manifest(spec.onnx_dir)
    nets, _ = networks_of(tracker)
    n = max(2, min(frames, len(sequence)))
    crops = record_crops(tracker, nets, [sequence], max(1, repeats), max(1, n // max(1, repeats)), 1)
    entries = {f"{e['role']}-{e['name']}": e for e in manifest["networks"]}
    rows: dict[str, Any] = {}
    for net in nets:
        entry = entries.get(net.key)
        if entry is None or not (entry.get("int8") or {}).get("files"):
            continue
        ort32 = OrtNetwork(entry, Path(spec.onnx_dir), precision="fp32")
        ort8 = OrtNetwork(entry, Path(spec.onnx_dir), precision="int8")
        method = getattr(net.module, net.method)
        for shape, samples in crops[net.key].items():
            if (None not in ort32.sessions) and (shape[2], shape[3]) not in ort32.sessions:
                continue
            calls = [_torch_call(net, flat) for flat in samples]
            times: dict[str, list[float]] = {"torch": [], "ort_fp32": [], "ort_int8": []}
            with torch.inference_mode():
                for _ in range(max(0, warmup)):
                    method(*calls[0]), ort32.run(samples[0]), ort8.run(samples[0])
                for c, f in zip(calls, samples):  # interleaved, crop by crop; CPU time of this process
                    one = {
                        "torch": lambda c=c, m=method: m(*c),
                        "ort_fp32": lambda f=f, o=ort32: o.run(f),
                        "ort_int8": lambda f=f, o=ort8: o.run(f),
                    }
                    for k, ms in interleaved_rounds_ms(one, 1, 0, (time.process_time,)).items():
                        times[k].append(ms[0][0])
                ref = [a for f in samples for a in ort32.run(f)]
                got = [a for f in samples for a in ort8.run(f)]
                want = [to_numpy(t) for c in calls for t in flatten(method(*c))[0]]
            med = {k: statistics.median(v) for k, v in times.items()}
            rows[f"{net.key} {shape[2]}x{shape[3]}"] = {
                "torch_fp32_ms": med["torch"],
                "ort_fp32_ms": med["ort_fp32"],
                "ort_int8_ms": med["ort_int8"],
                "int8_speedup_vs_ort_fp32": med["ort_fp32"] / med["ort_int8"],
                "int8_speedup_vs_torch_fp32": med["torch"] / med["ort_int8"],
                "psnr_int8_vs_fp32_db": psnr_db(ref, got),
                "psnr_ort_fp32_vs_torch_db": psnr_db(want, ref),
                "crops": len(samples),
            }
    trackers = {
        "torch_fp32": tracker,
        "ort_fp32": spec.replace(precision="fp32").build_tracker(),
        "ort_int8": spec.replace(precision="int8").build_tracker(),
    }
    loaded = [sequence.frame(i) for i in range(n)]
    box = sequence.init_box
    steps: dict[str, list[float]] = {k: [] for k in trackers}
    for _ in range(max(1, min(3, repeats))):
        for k, tr in trackers.items():
            steps[k].append(step_ms(tr, loaded, box, warmup))
    chain = {f"{k}_ms": statistics.median(v) for k, v in steps.items()}
    chain["int8_speedup_vs_ort_fp32"] = chain["ort_fp32_ms"] / chain["ort_int8_ms"]
    chain["int8_speedup_vs_torch_fp32"] = chain["torch_fp32_ms"] / chain["ort_int8_ms"]
    return {
        "networks": rows,
        "chain_step": chain,
        "sequence": sequence.name,
        "frames": n,
        "calibration": manifest["quantization"]["calibration"],
    }


def _torch_call(net, flat):
    """The torch arguments of a network call from the flat file inputs (tensors; template features for
    the track branch in the tracker's nesting)."""
    import torch

    from nighttrack.onnx_common import example_inputs, unflatten

    tensors = [torch.from_numpy(a) for a in flat]
    if net.method == "forward":
        return (tensors[0],)
    _, tree, _ = example_inputs(net, net.calls[0]) if net.calls else (None, None, None)
    if tree is None:
        return tuple(tensors) if net.method == "template" else (tensors[0], tensors[1:])
    return tuple(unflatten(tree, tensors))


def format_int8(r: dict[str, Any]) -> str:
    """The torch fp32 / ORT fp32 / ORT int8 table."""
    header = (
        f"{'network (crop)':<34}{'torch fp32':>11}{'ORT fp32':>10}{'ORT int8':>10}"
        f"{'int8 / ORT fp32':>17}{'PSNR int8 vs fp32':>19}"
    )
    lines = [f"int8 (CPU ms per crop, medians; crops of {r['sequence']}, {r['frames']} frames)", header]
    lines.append("-" * len(header))
    for name, q in r["networks"].items():
        lines.append(
            f"{name:<34}{q['torch_fp32_ms']:>11.3f}{q['ort_fp32_ms']:>10.3f}{q['ort_int8_ms']:>10.3f}"
            f"{q['int8_speedup_vs_ort_fp32']:>16.2f}x{q['psnr_int8_vs_fp32_db']:>16.2f} dB"
        )
    c = r["chain_step"]
    lines.append(
        f"{'tracker step with the chain (wall)':<34}{c['torch_fp32_ms']:>11.3f}{c['ort_fp32_ms']:>10.3f}"
        f"{c['ort_int8_ms']:>10.3f}{c['int8_speedup_vs_ort_fp32']:>16.2f}x"
    )
    cal = r["calibration"]
    lines.append(
        f"calibration: seed {cal.get('seed')} ({cal.get('split')} split), sha256 {cal['sha256'][:16]}"
    )
    return "\n".join(lines)


def run_part(args: argparse.Namespace) -> int:
    """``bench --part NAME [OPTIONS]``: one part against its reference (:mod:`.bench_parts`)."""
    from nighttrack.errors import InputContractError

    from .bench_parts import PARTS
    from .bench_parts import run_part as run_one

    if not args.part:
        raise InputContractError(f"bench --part: name a part: {', '.join(PARTS)}")
    given = [
        dest for dest, default in args._chain_defaults.items() if getattr(args, dest, default) != default
    ]
    if given:
        flag = "--" + given[0].replace("_", "-")
        raise InputContractError(
            f"bench: {flag} is an option of the chain timing, not of --part; give the part's options after "
            f"its name (nighttrack bench --part {args.part[0]} --help)"
        )
    run_one(args.part[0], args.part[1:])
    return 0


def run(args: argparse.Namespace) -> int:
    if args.part is not None:
        return run_part(args)
    import torch

    from nighttrack.executors import set_threads
    from nighttrack.io import atomic_write_json

    set_threads(max(1, args.threads))  # torch's and OpenCV's (the CF trackers run in OpenCV)
    spec = run_spec(args)
    benchmark = load_benchmark_arg(args)
    sequence = benchmark[args.sequence] if args.sequence else benchmark.sequences[0]
    sizes = (args.frames, args.repeats, args.warmup, args.template_size, args.search_size)
    ort_result = None
    if spec.backend == "onnxruntime":
        ort_spec = spec
        ort_result = measure(ort_spec, sequence, *sizes, precisions=False)  # exports first, if needed
        spec = spec.replace(backend="torch", onnx_dir=None, precision="fp32")
    result = measure(spec, sequence, *sizes, all_precisions=args.all_precisions)
    result["threads"] = torch.get_num_threads()
    result["benchmark"] = benchmark.name
    print(format_result(result))
    if ort_result is not None:
        rows = compare_backends(result, ort_result)
        result["backends"] = {"onnxruntime": ort_result, "comparison": rows}
        print()
        print(format_result({k: v for k, v in ort_result.items() if k != "machine"}))
        print()
        print(format_comparison(rows))
        from nighttrack.onnx_common import read_manifest

        if ort_spec.onnx_dir and read_manifest(ort_spec.onnx_dir).get("quantization"):
            q = int8_table(ort_spec, sequence, args.frames, args.repeats, args.warmup)
            result["backends"]["int8"] = q
            print()
            print(format_int8(q))
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0
