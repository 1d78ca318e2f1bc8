"""The small CGDenoiser on the CPU: where its time goes, and candidate redesigns against cgd/small's network.

Everything runs in one process on one 1 x 3 x S x S search crop (287 by default) and is measured in
**CPU time of this thread** (``time.thread_time``, 1 torch thread: ``--threads`` must be 1), as medians
of ``--repeats`` calls after ``--warmup`` calls, interleaved round by round (every candidate once per
round): on a shared, loaded machine wall times drift with the load, the ratios of interleaved thread
times much less. It runs in a nighttrack process: one OpenCV thread and glibc keeping freed memory
(``nighttrack.allocator``), which makes the larger maps faster than in a plain Python process with the
defaults (``half`` at 287 on a 2-core AMD EPYC, AVX2: 31-35 against 48 ms, ``ref`` 14-16 ms in both).

1. ``--profile``: the bundled ``small`` configuration at its ``quarter`` resolution (the reference), its
   time per module (forward hooks, :func:`nighttrack.timing.module_times_ms`; nested modules include
   their children; hook overhead a few %), medians of max(3, repeats // 2) calls after one.
2. The candidates, each as ``get_config("small", **overrides)`` plus stage options (cgd.yaml is not
   changed; a candidate that wins is trained first, then registered): ms per crop and the ratio
   reference / candidate (> 1: faster; the median of the per-round ratios). Random weights: speed does
   not depend on the weights; quality (SynthDark val PSNR, tracking AUC) needs each candidate trained
   through its resolution (a training preset's ``resolution``), listed under ``train:`` for that.
   ``half`` and ``native`` are the stage's other resolutions (``half`` was the default before the
   tracker-trained weights).
3. ``--official``: the official-size network (exact, the released architecture) at 256 x 256, the GPU
   target, for scale (medians of max(3, repeats // 3) calls after one).

JSON: ``clock``, ``size``, ``profile`` (``whole_ms`` with the hooks on, ``modules``: name -> ms),
``candidates`` (name, ms, speedup, params, overrides, options, what), ``official_256_ms``.

Usage: ``nice -n 19 nighttrack bench --part cgd-cpu [--repeats 15] [--size 287] [--profile] [--compile]
[--official] [--only NAME,...] [--json out.json]``
"""

from __future__ import annotations

import argparse
from typing import Any

from . import add_common_arguments

HELP = "the small CGD on the CPU: per-module profile, candidate redesigns against cgd/small, --official"
SMOKE = ["--size", "48", "--profile", "--only", "ref,dec0-eighth", "--repeats", "1", "--warmup", "0"]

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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=15, warmup=2)
    parser.add_argument("--size", type=int, default=287, help="search crop size in pixels (default 287)")
    parser.add_argument("--profile", action="store_true", help="also the reference's time per module")
    parser.add_argument("--compile", action="store_true", help="also compile=network (slow to compile)")
    parser.add_argument("--official", action="store_true", help="also the official network at 256 x 256")
    parser.add_argument("--only", default=None, help="comma-separated candidate names (ref always)")


def build(overrides: dict[str, Any], options: dict[str, Any]) -> Any:
    """A random-weights ``small`` stage with ``overrides`` (fp32; the PE is not built: inference only)."""
    import torch

    from nighttrack.denoisers import build_denoiser
    from nighttrack.denoisers.config import get_config

    cfg = get_config("small", with_pe=False, **overrides)
    torch.manual_seed(0)
    return build_denoiser("cgd", weights="random", config=cfg, precision="fp32", **options).eval()


def profiled_modules(net: Any) -> dict[str, Any]:
    """The modules of ``net`` the profile reports: down to depth 3 (``a.b.c``), and down to depth 5
    inside the kernel learner's extractor (``*.extract.*``)."""
    out = {}
    for name, module in net.named_modules():
        depth = name.count(".")
        if not name or depth > 4 or (depth > 2 and ".extract." not in name):
            continue
        out[name] = module
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    import statistics
    import time

    import torch

    from nighttrack.errors import InputContractError, UnknownNameError
    from nighttrack.timing import interleaved_rounds_ms, median_ms, median_ratio, module_times_ms

    from . import check_positive

    check_positive(args, "size")
    if args.threads != 1:  # other threads' work is not this thread's; their spin-waits inflate process time
        raise InputContractError(
            f"bench --part cgd-cpu: it times one thread's CPU time: --threads must be 1, got {args.threads}"
        )
    clock, clock_name = time.thread_time, "CPU time of this thread"
    chosen = CANDIDATES + (COMPILED if args.compile else [])
    if args.only:
        names = [c[0] for c in chosen]
        for name in args.only.split(","):
            if name not in names:
                raise UnknownNameError("cgd-cpu --only candidate", name, names)
        keep = {"ref", *args.only.split(",")}
        chosen = [c for c in chosen if c[0] in keep]
    print(f"clock: {clock_name}")
    x = torch.rand(1, 3, args.size, args.size, generator=torch.Generator().manual_seed(0))
    result: dict[str, Any] = {"clock": clock_name, "size": args.size}
    with torch.inference_mode():
        if args.profile:
            stage = build({}, {})
            whole, modules = module_times_ms(
                lambda: stage(x), profiled_modules(stage.net), max(3, args.repeats // 2), 1, clock
            )
            result["profile"] = {"whole_ms": whole, "modules": modules}
            print(f"\nsmall at quarter, {args.size}: CPU ms per module (nested rows include their children)")
            print(f"  {'(whole stage, hooks on)':<44}{whole:>8.2f}")
            for name, ms in modules.items():
                print(f"  {name:<44}{ms:>8.2f}")
        stages = {name: build(o, s) for name, o, s, _ in chosen}
        rounds = interleaved_rounds_ms(
            {n: (lambda s=s: s(x)) for n, s in stages.items()}, args.repeats, args.warmup, (clock,)
        )
        ms = {n: statistics.median(r[0] for r in rs) for n, rs in rounds.items()}
        params = {n: sum(p.numel() for p in s.net.parameters()) for n, s in stages.items()}
        print(f"\ncandidates on a {args.size} crop, medians of {args.repeats} interleaved calls")
        header = f"{'candidate':<22}{'ms':>9}{'ref / it':>10}{'params':>10}  what"
        print(header + "\n" + "-" * (len(header) + 40))
        rows = []
        for name, overrides, options, what in chosen:
            speedup = median_ratio(rounds["ref"], rounds[name])
            rows.append({"name": name, "ms": ms[name], "speedup": speedup, "params": params[name],
                         "overrides": overrides, "options": options, "what": what})  # fmt: skip
            print(f"{name:<22}{ms[name]:>9.2f}{speedup:>9.2f}x{params[name]:>10,}  {what}")
        result["candidates"] = rows
        print("\ntrain: each candidate with its overrides through its resolution (preset cpu-chain-task);")
        print("       then SynthDark val PSNR and the chain's tracking AUC complete this table.")
        if args.official:
            from nighttrack.denoisers import build_denoiser

            off = build_denoiser("cgd", weights="random", config="official", precision="fp32").eval()
            y = torch.rand(1, 3, 256, 256)
            result["official_256_ms"] = median_ms(lambda: off(y), max(3, args.repeats // 3), 1, clock)
            print(
                f"\nofficial network at 256 x 256: {result['official_256_ms']:.1f} ms per image "
                f"({clock_name})"
            )
    return result
