"""What glibc's allocator setting is worth per frame: the tracker alone and the chain, default vs kept memory.

glibc's adaptive defaults cannot be restored once changed, so the two settings run in separate child
processes, alternated ``--rounds`` times (default, kept, default, kept, ...) so that a shared machine's
drifting speed hits both alike: a *default* child leaves the allocator untouched, a *kept* child calls
``nighttrack.allocator.keep_freed_memory()`` (what every nighttrack command does). Each child builds the
tracker alone and the chain, warms them up, and times one ``init`` and ``--frames`` ``track`` calls of
each on the same preloaded frames (median CPU ms per frame, ``time.process_time``, and minor page faults
per frame). The parent prints per part and setting the median over the rounds, the ratio default /
kept (> 1: keeping memory is faster) and the chain / tracker ratio of each, with the CPU kind; each
child's figures come first (glibc's adaptive thresholds land in a different state from run to run).

    .venv/bin/python scripts/bench_allocator.py --frames 40 --rounds 4
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys

SETTINGS = ("default", "kept")


def part_ms(tracker, frames, box) -> tuple[float, float]:
    """Median CPU ms per ``track`` call (``nighttrack bench``'s timing) and minor page faults per frame."""
    from nighttrack.commands.bench import per_frame

    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    cpu = per_frame({"part": tracker}, frames, box, passes=1, warmup=0)["parts"]["part"]["frame_cpu_ms"]
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
    return cpu, faults / (len(frames) - 1)


def child(args: argparse.Namespace) -> None:
    """One measurement in this process; prints one JSON line."""
    import torch
    from nighttrack.benchmarks import load_benchmark

    from nighttrack.allocator import keep_freed_memory
    from nighttrack.pipeline import build_pipeline

    if args.child == "kept" and not keep_freed_memory():
        raise SystemExit("keep_freed_memory() did not apply here (not glibc?)")
    torch.set_num_threads(1)
    seq = load_benchmark("synthdark-mini").sequences[0]
    frames = [seq.frame(i) for i in range(min(args.frames + 1, len(seq)))]
    parts = {
        "tracker alone": build_pipeline(tracker="siamrpnpp").tracker,
        "chain": build_pipeline(tracker="siamrpnpp", enhancer=args.enhancer, denoiser=args.denoiser).tracker,
    }
    out = {"frames": len(frames) - 1, "sequence": seq.name}
    with torch.inference_mode():
        for tracker in parts.values():
            part_ms(tracker, frames[:6], seq.init_box)  # warm-up
        for name, tracker in parts.items():
            out[name] = part_ms(tracker, frames, seq.init_box)
    print(json.dumps(out))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=40, help="frames per pass (default 40)")
    parser.add_argument("--rounds", type=int, default=4, help="children of each setting (default 4)")
    parser.add_argument("--enhancer", default="dce")
    parser.add_argument("--denoiser", default="cgd")
    parser.add_argument("--child", choices=SETTINGS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return

    from nighttrack.precision import cpu_info

    info = cpu_info()
    print(f"{info.header(1)} per child")
    env = {**os.environ, "NIGHTTRACK_KEEP_FREED_MEMORY": "1"}
    runs: dict[str, list[dict]] = {s: [] for s in SETTINGS}
    base = [sys.executable, __file__, "--frames", str(args.frames), "--enhancer", args.enhancer]
    for _ in range(args.rounds):
        for setting in SETTINGS:
            cmd = [*base, "--denoiser", args.denoiser, "--child", setting]
            done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            runs[setting].append(json.loads(done.stdout.strip().splitlines()[-1]))
    first = runs["kept"][0]
    print(f"{first['frames']} frames of {first['sequence']}, {args.rounds} alternated children per setting")
    for s in SETTINGS:
        rows = ", ".join(
            f"{r['tracker alone'][0]:.1f} / {r['chain'][0]:.1f} ms ({r['chain'][1]:.0f})" for r in runs[s]
        )
        print(f"each {s} child, tracker / chain per frame (chain's faults per frame): {rows}")
    print(f"{'part':<16}{'default ms':>12}{'faults':>9}{'kept ms':>10}{'faults':>9}{'default / kept':>16}")
    med = {}
    for name in ("tracker alone", "chain"):
        for s in SETTINGS:
            med[(name, s)] = statistics.median(r[name][0] for r in runs[s])
            med[(name, s, "faults")] = statistics.median(r[name][1] for r in runs[s])
        d, k = med[(name, "default")], med[(name, "kept")]
        fd, fk = med[(name, "default", "faults")], med[(name, "kept", "faults")]
        print(f"{name:<16}{d:>12.3f}{fd:>9.0f}{k:>10.3f}{fk:>9.0f}{d / k:>15.2f}x")
    for s in SETTINGS:
        print(f"chain / tracker alone, {s}: {med[('chain', s)] / med[('tracker alone', s)]:.2f}x")


if __name__ == "__main__":
    main()
