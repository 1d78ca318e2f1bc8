"""The small CGDenoiser on the CPU: where its time goes, and the speed of candidate redesigns.

Everything runs in one process with 1 torch thread on one 1 x 3 x S x S search crop (287 by default),
and is measured in **CPU time of this thread** (``time.thread_time``), as medians of ``--runs`` calls
interleaved round by round (every candidate once per round): on a shared, loaded machine wall times
drift with the load, the ratios of interleaved thread times much less. The header names the CPU.

1. ``--profile``: the bundled ``small`` configuration at its ``quarter`` resolution (the reference), its
   time per module (forward hooks; nested modules include their children; hook overhead a few %).
2. The candidates, each as ``get_config("small", **overrides)`` plus stage options (cgd.yaml is not
   changed; a candidate that wins is trained first, then registered): ms per crop and the ratio
   reference / candidate (> 1: faster). Random weights: speed does not depend on the weights; quality
   (SynthDark val PSNR, tracking AUC) needs each candidate trained through its resolution (a training
   preset's ``resolution``), listed under ``train:`` for that. ``half`` and ``native`` are the stage's
   other resolutions (``half`` was the default before the tracker-trained weights).
3. ``--official``: the official-size network (exact, the released architecture) at 256 x 256, the GPU
   target, for scale.

Usage: ``nice -n 19 .venv/bin/python scripts/bench_cgd_cpu.py [--runs 15] [--size 287] [--profile]
[--compile] [--official] [--only NAME,...] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import torch

from nighttrack import timing

#: (name, CGDConfig overrides of ``small``, stage options, what it changes). ``ref`` is ``cgd/small``'s
#: network (the default until ``small-fast``); ``small-fast`` is the bundled default's.
CANDIDATES: list[tuple[str, dict[str, Any], dict[str, Any], str]] = [
    ("ref", {}, {}, "small at quarter (cgd/small, the previous default): dim 4, 2 heads, ffn 2.66"),
    ("nchw", {}, {"channels_last": False}, "same network, NCHW memory format (maths unchanged)"),
    ("kernels", {}, {"compile": "kernels"}, "same network, compiled LayerNorm + attention map"),
    ("half", {}, {"resolution": "half"}, "small at half the crop's size (the previous default)"),
    ("native", {}, {"resolution": "native"}, "small at the crop's own size"),
    ("eighth", {}, {"resolution": "eighth"}, "small at an eighth of the crop's size (cgd/small-eighth)"),
    ("heads1", {"num_heads": 1}, {}, "one attention head"),
    ("ffn1", {"ffn_expansion_factor": 1.0}, {}, "GDFN hidden width x1.0"),
    ("ffn2", {"ffn_expansion_factor": 2.0}, {}, "GDFN hidden width x2.0"),
    ("heads1-ffn1", {"num_heads": 1, "ffn_expansion_factor": 1.0}, {}, "both"),
    ("dim3-heads1", {"dim": 3, "num_heads": 1}, {}, "dim 3 (condition 48 ch), one head"),
    ("dim3-heads1-ffn1", {"dim": 3, "num_heads": 1, "ffn_expansion_factor": 1.0}, {}, "all three"),
    ("dim8", {"dim": 8}, {}, "twice the width (condition 128 ch)"),
    ("dim8-eighth", {"dim": 8}, {"resolution": "eighth"}, "twice the width at an eighth"),
    ("blocks2", {"ce_blocks": [2, 2], "decoder_blocks": [2, 2]}, {}, "two transformer blocks per stage"),
    ("dec0", {"decoder_blocks": [0, 0]}, {}, "no transformer blocks in the decoder (NRTC keeps its two)"),
    ("dec0-eighth", {"decoder_blocks": [0, 0]}, {"resolution": "eighth"}, "dec0 at an eighth"),
    (
        "dec0-h1f1-eighth",
        {"decoder_blocks": [0, 0], "num_heads": 1, "ffn_expansion_factor": 1.0},
        {"resolution": "eighth"},
        "dec0, one head, GDFN x1.0, at an eighth",
    ),
    (
        "ce10-dec0-eighth",
        {"ce_blocks": [1, 0], "decoder_blocks": [0, 0]},
        {"resolution": "eighth"},
        "one transformer block in all (NRTC's first), at an eighth",
    ),
    (
        "dec0-k16-eighth",
        {"decoder_blocks": [0, 0], "condition_input": 16},
        {"resolution": "eighth"},
        "dec0 with a 16 x 16 kernel-learner input, at an eighth (small-fast, channels-last)",
    ),
    (
        "small-fast",
        {"decoder_blocks": [0, 0], "condition_input": 16, "channels_last": False},
        {"resolution": "eighth"},
        "the bundled default's network (small-fast: dec0-k16-eighth in NCHW)",
    ),
    (
        "ce10-dec0-k16-eighth",
        {"ce_blocks": [1, 0], "decoder_blocks": [0, 0], "condition_input": 16},
        {"resolution": "eighth"},
        "one transformer block, a 16 x 16 kernel-learner input, at an eighth",
    ),
]
#: Only with ``--compile`` (about a minute of compilation per input size on a 2-core machine).
COMPILED = [("network", {}, {"compile": "network"}, "same network, whole graph compiled, frozen weights")]


def build(overrides: dict[str, Any], options: dict[str, Any]) -> torch.nn.Module:
    """A random-weights ``small`` stage with ``overrides`` (fp32; the PE is not built: inference only)."""
    from nighttrack.denoisers import build_denoiser
    from nighttrack.denoisers.config import get_config

    cfg = get_config("small", with_pe=False, **overrides)
    torch.manual_seed(0)
    return build_denoiser("cgd", weights="random", config=cfg, precision="fp32", **options).eval()


def interleaved_ms(fns: dict[str, Callable[[], Any]], runs: int, warmup: int = 2) -> dict[str, float]:
    """Median CPU ms of this thread per call of each function, calls interleaved round by round."""
    return timing.interleaved_ms(fns, runs, warmup, clock=time.thread_time)


def profile(stage: torch.nn.Module, x: torch.Tensor, runs: int) -> dict[str, float]:
    """CPU ms per call of each module of ``stage.net`` down to the blocks' parts (forward hooks)."""
    total: dict[str, float] = defaultdict(float)
    start: dict[str, float] = {}
    handles = []
    for name, m in stage.net.named_modules():
        depth = name.count(".")
        if not name or depth > 4 or (depth > 2 and ".extract." not in name):
            continue

        def pre(_m, _i, n=name):
            start[n] = time.thread_time()

        def post(_m, _i, _o, n=name):
            total[n] += time.thread_time() - start[n]

        handles += [m.register_forward_pre_hook(pre), m.register_forward_hook(post)]
    stage(x)
    total.clear()
    tic = time.thread_time()
    for _ in range(runs):
        stage(x)
    whole = (time.thread_time() - tic) * 1000.0 / runs
    for h in handles:
        h.remove()
    out = {"(whole stage, hooks on)": whole}
    out.update({n: v * 1000.0 / runs for n, v in total.items()})
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--size", type=int, default=287)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--compile", action="store_true", help="also compile=network (slow to compile)")
    ap.add_argument("--official", action="store_true", help="also the official network at 256 x 256")
    ap.add_argument("--only", default=None, help="comma-separated candidate names (ref always)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    from nighttrack.precision import cpu_info

    info = cpu_info()
    print(f"{info.header(1)}; CPU time of this thread")
    x = torch.rand(1, 3, args.size, args.size, generator=torch.Generator().manual_seed(0))
    result: dict[str, Any] = {"cpu": info.model, "capability": info.label, "size": args.size}
    with torch.inference_mode():
        if args.profile:
            prof = profile(build({}, {}), x, max(3, args.runs // 2))
            result["profile"] = prof
            print(f"\nsmall at quarter, {args.size}: CPU ms per module (nested rows include their children)")
            for name, ms in prof.items():
                print(f"  {name:<44}{ms:>8.2f}")
        chosen = CANDIDATES + (COMPILED if args.compile else [])
        if args.only:
            keep = {"ref", *args.only.split(",")}
            chosen = [c for c in chosen if c[0] in keep]
        stages = {name: build(o, s) for name, o, s, _ in chosen}
        ms = interleaved_ms({n: (lambda s=s: s(x)) for n, s in stages.items()}, args.runs)
        params = {n: sum(p.numel() for p in s.net.parameters()) for n, s in stages.items()}
        ref = ms["ref"]
        print(f"\ncandidates on a {args.size} crop, medians of {args.runs} interleaved calls")
        header = f"{'candidate':<22}{'ms':>9}{'ref / it':>10}{'params':>10}  what"
        print(header + "\n" + "-" * (len(header) + 40))
        rows = []
        for name, overrides, options, what in chosen:
            rows.append({"name": name, "ms": ms[name], "speedup": ref / ms[name], "params": params[name],
                         "overrides": overrides, "options": options, "what": what})  # fmt: skip
            print(f"{name:<22}{ms[name]:>9.2f}{ref / ms[name]:>9.2f}x{params[name]:>10,}  {what}")
        result["candidates"] = rows
        print("\ntrain: each candidate with its overrides through its resolution (preset cpu-chain-task);")
        print("       then SynthDark val PSNR and the chain's tracking AUC complete this table.")
        if args.official:
            from nighttrack.denoisers import build_denoiser

            off = build_denoiser("cgd", weights="random", config="official", precision="fp32").eval()
            y = torch.rand(1, 3, 256, 256)
            off_ms = interleaved_ms({"official": lambda: off(y)}, max(3, args.runs // 3), warmup=1)
            result["official_256_ms"] = off_ms["official"]
            print(f"\nofficial network at 256 x 256: {off_ms['official']:.1f} ms per image (CPU, 1 thread)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
