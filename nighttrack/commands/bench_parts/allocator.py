"""What glibc's allocator setting is worth per frame: the tracker alone and the chain, in processes with the
default allocator against processes that keep freed memory.

glibc's adaptive defaults cannot be restored once changed, so the two settings run in separate child
processes, alternated ``--repeats`` rounds (default, kept, default, kept, ...) so that a shared machine's
drifting speed hits both alike: a *default* child leaves the allocator untouched, a *kept* child calls
``nighttrack.allocator.keep_freed_memory()`` (what every nighttrack command does). Each child builds the
tracker alone and the chain, warms them up (``--warmup`` passes over 6 frames), and times one ``init``
and ``--frames`` ``track`` calls of each on the same preloaded frames (median CPU ms per ``track`` call,
``time.process_time``, through nighttrack.timing; and minor page faults per frame). This process prints
each child's figures (glibc's adaptive thresholds land in a different state from run to run), then per
part and setting the median over the rounds, the ratio default / kept (> 1: keeping memory is faster)
and the chain / tracker ratio of each.

Usage: nighttrack bench --part allocator [--frames 40] [--repeats 4] [--enhancer dce] [--denoiser cgd]
[--benchmark synthdark-mini | --synthetic]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from . import add_common_arguments

HELP = "glibc allocator: default vs kept freed memory, tracker alone and chain per frame, child processes"
SMOKE = [
    *("--frames", "3", "--repeats", "1", "--warmup", "0"),
    *("--enhancer", "gamma", "--denoiser", "none", "--synthetic"),
]

SETTINGS = ("default", "kept")
PARTS = ("tracker alone", "chain")
#: Frames of one warm-up pass (init on the first, track on the others).
WARMUP_FRAMES = 6


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(
        parser,
        repeats=4,
        warmup=1,
        repeats_help="rounds, each a default and a kept child process",
        warmup_help="untimed passes over 6 frames in each child first",
    )
    parser.add_argument("--frames", type=int, default=40, help="timed track calls per child (default 40)")
    parser.add_argument("--enhancer", default="dce", help="the chain's enhancer (default dce)")
    parser.add_argument("--denoiser", default="cgd", help="the chain's denoiser (default cgd)")
    parser.add_argument(
        "--benchmark",
        default="synthdark-mini",
        help="benchmark folder or name whose first sequence gives the frames (default synthdark-mini, "
        "generated into the cache once)",
    )
    parser.add_argument(
        "--synthetic",
        action="store_true",
        help="frames rendered in memory instead (a textured square moving over noise, 320 x 240)",
    )


def part_ms(tracker, frames: list, box) -> tuple[float, float]:
    """Median CPU ms per ``track`` call after one ``init`` on ``frames[0]``, and minor page faults per
    frame (``init`` included)."""
    import resource
    import statistics
    import time

    from nighttrack.timing import interleaved_rounds_ms

    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    tracker.init(frames[0], box)
    steps = iter(frames[1:])
    rounds = interleaved_rounds_ms(
        {"track": lambda: tracker.track(next(steps))}, len(frames) - 1, 0, (time.process_time,)
    )["track"]
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
    return statistics.median(r[0] for r in rounds), faults / (len(frames) - 1)


def child(
    setting: str,
    frames: int,
    enhancer: str,
    denoiser: str,
    threads: int,
    warmup: int,
    benchmark: str = "synthdark-mini",
    synthetic: bool = False,
) -> dict:
    """One measurement in this process (a fresh one: the allocator's state is the process's)."""
    import torch

    from nighttrack.allocator import _ALLOCATOR, keep_freed_memory
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.executors import set_threads
    from nighttrack.pipeline import build_pipeline

    if setting == "kept" and not keep_freed_memory():
        raise SystemExit("keep_freed_memory() did not apply here (not glibc?)")
    if setting == "default" and _ALLOCATOR.get("kept"):
        raise SystemExit("the allocator was changed before the default child measured")
    set_threads(threads)
    if synthetic:
        from .runner import sequences

        seq = sequences(1, frames + 1)[0]
    else:
        seq = load_benchmark(benchmark).sequences[0]
    loaded = [seq.frame(i) for i in range(min(frames + 1, len(seq)))]
    parts = {
        "tracker alone": build_pipeline(tracker="siamrpnpp").tracker,
        "chain": build_pipeline(tracker="siamrpnpp", enhancer=enhancer, denoiser=denoiser).tracker,
    }
    out: dict[str, Any] = {
        "frames": len(loaded) - 1,
        "sequence": seq.name,
        "kept": bool(_ALLOCATOR.get("kept")),
    }
    with torch.inference_mode():
        for _ in range(warmup):
            for tracker in parts.values():
                part_ms(tracker, loaded[:WARMUP_FRAMES], seq.init_box)
        for name, tracker in parts.items():
            out[name] = part_ms(tracker, loaded, seq.init_box)
    return out


def child_main(argv: Sequence[str] | None = None) -> None:
    """Entry of a child process: its options as JSON in ``argv[0]``; prints one JSON line."""
    import json

    options = json.loads((sys.argv[1:] if argv is None else argv)[0])
    print(json.dumps(child(**options)))


def run_child(options: dict[str, Any]) -> dict[str, Any]:
    """Run :func:`child` in a fresh Python process and return its measurement."""
    import json
    import os
    import subprocess

    from nighttrack.errors import NightTrackError

    code = "from nighttrack.commands.bench_parts.allocator import child_main; child_main()"
    # the kept child must keep memory even when this process was told not to
    env = {**os.environ, "NIGHTTRACK_KEEP_FREED_MEMORY": "1"}
    done = subprocess.run(
        [sys.executable, "-c", code, json.dumps(options)], env=env, capture_output=True, text=True
    )
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise NightTrackError(f"bench --part allocator: the {options['setting']} child failed: {last}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def run(args: argparse.Namespace) -> dict[str, Any]:
    import statistics

    from nighttrack.errors import InputContractError

    if args.frames < 2:
        raise InputContractError(f"bench --part allocator: --frames must be at least 2, got {args.frames}")
    options = {
        "frames": args.frames,
        "enhancer": args.enhancer,
        "denoiser": args.denoiser,
        "threads": args.threads,
        "warmup": args.warmup,
        "benchmark": args.benchmark,
        "synthetic": args.synthetic,
    }
    runs: dict[str, list[dict]] = {s: [] for s in SETTINGS}
    for _ in range(args.repeats):
        for setting in SETTINGS:
            runs[setting].append(run_child({**options, "setting": setting}))
    first = runs["kept"][0]
    print(
        f"{first['frames']} frames of {first['sequence']}, {args.repeats} alternated children per setting, "
        f"{args.threads} torch thread(s) per child"
    )
    for s in SETTINGS:
        rows = ", ".join(
            f"{r['tracker alone'][0]:.1f} / {r['chain'][0]:.1f} ms ({r['chain'][1]:.0f})" for r in runs[s]
        )
        print(f"each {s} child, tracker / chain per frame (chain's faults per frame): {rows}")
    print(f"{'part':<16}{'default ms':>12}{'faults':>9}{'kept ms':>10}{'faults':>9}{'default / kept':>16}")
    out: dict[str, Any] = {
        "frames": first["frames"],
        "sequence": first["sequence"],
        "repeats": args.repeats,
        "enhancer": args.enhancer,
        "denoiser": args.denoiser,
        "children": runs,
        "parts": {},
    }
    for name in PARTS:
        row: dict[str, float] = {}
        for s in SETTINGS:
            row[f"{s}_cpu_ms"] = statistics.median(r[name][0] for r in runs[s])
            row[f"{s}_faults"] = statistics.median(r[name][1] for r in runs[s])
        row["ratio_default_kept"] = row["default_cpu_ms"] / row["kept_cpu_ms"]
        out["parts"][name] = row
        print(
            f"{name:<16}{row['default_cpu_ms']:>12.3f}{row['default_faults']:>9.0f}{row['kept_cpu_ms']:>10.3f}"
            f"{row['kept_faults']:>9.0f}{row['ratio_default_kept']:>15.2f}x"
        )
    out["chain_over_tracker"] = {}
    for s in SETTINGS:
        ratio = out["parts"]["chain"][f"{s}_cpu_ms"] / out["parts"]["tracker alone"][f"{s}_cpu_ms"]
        out["chain_over_tracker"][s] = ratio
        print(f"chain / tracker alone, {s}: {ratio:.2f}x")
    return out
