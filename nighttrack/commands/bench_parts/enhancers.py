"""Each enhancer on tracker crops (127 x 127 template, 287 x 287 search) in fp32 and bf16, against the
fp32 time of a reference enhancer (``--reference``, default ``dce``) on the same crop in the same process.

For every enhancer and crop size: the median ms of ``--repeats`` timed calls (``--slow-repeats`` for
DarkLighter, seconds per call) in fp32 and in bf16 (CPU autocast; AMX where the CPU has it), the two
precisions' calls interleaved after ``--warmup`` untimed calls each; the bf16/fp32 time ratio (of the
medians), the fp32 time over the reference's fp32 time, and the largest and mean absolute difference
between the fp32 and the bf16 output. The crop is 1 x 3 x S x S RGB in [0, 0.25] (seeded by S). The
learned enhancers (DCE++, SCT, DarkLighter) have random weights: speed does not depend on them, the
precision difference does a little.

Usage: nighttrack bench --part enhancers [--enhancers none,gamma,clahe,dce,sct,darklighter]
[--sizes 127,287] [--repeats 5] [--slow-repeats 3] [--reference dce]
"""

from __future__ import annotations

import argparse
from typing import Any

from . import add_common_arguments, check_positive

HELP = "every enhancer on 127/287 crops, fp32 and bf16, against dce fp32"
SMOKE = [
    "--enhancers",
    "none,gamma,dce",
    "--sizes",
    "32",
    "--repeats",
    "1",
    "--slow-repeats",
    "1",
    "--warmup",
    "0",
]

#: Enhancers built with random weights (the learned ones); the others take no weights.
LEARNED = ("dce", "sct", "darklighter")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=5, warmup=2)
    parser.add_argument(
        "--enhancers",
        default="none,gamma,clahe,dce,sct,darklighter",
        help="comma-separated enhancer names (default none,gamma,clahe,dce,sct,darklighter)",
    )
    parser.add_argument(
        "--sizes", default="127,287", help="comma-separated crop sides in px (default 127,287)"
    )
    parser.add_argument(
        "--slow-repeats",
        type=int,
        default=3,
        help="timed calls for darklighter (seconds per call; default 3)",
    )
    parser.add_argument(
        "--reference", default="dce", help="enhancer whose fp32 time is the reference (1.000; default dce)"
    )


def _names(value: str, option: str) -> list[str]:
    from nighttrack.errors import InputContractError

    names = [s.strip() for s in value.split(",") if s.strip()]
    if not names:
        raise InputContractError(f"bench --part enhancers: {option} names nothing")
    return names


def _sizes(value: str) -> list[int]:
    from nighttrack.errors import InputContractError

    try:
        sizes = [int(s) for s in _names(value, "--sizes")]
    except ValueError:
        raise InputContractError(f"bench --part enhancers: --sizes must be integers, got {value!r}") from None
    if min(sizes) < 1:
        raise InputContractError(f"bench --part enhancers: --sizes must be at least 1, got {value!r}")
    return sizes


def run(args: argparse.Namespace) -> dict[str, Any]:
    from nighttrack.logs import quieter

    with quieter():  # the "randomly initialised" notices of the random-weight networks
        return _measure(args)


def _measure(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from nighttrack.enhancers import build_enhancer
    from nighttrack.errors import InputContractError
    from nighttrack.precision import autocast
    from nighttrack.timing import interleaved_ms

    check_positive(args, "slow_repeats")
    names = _names(args.enhancers, "--enhancers")
    sizes = _sizes(args.sizes)
    if args.reference not in names:
        raise InputContractError(
            f"bench --part enhancers: --reference {args.reference!r} is not one of "
            f"--enhancers {args.enhancers!r}"
        )
    torch.manual_seed(0)
    stages = {
        name: build_enhancer(name, weights="random") if name in LEARNED else build_enhancer(name)
        for name in names
    }
    ref = args.reference
    print(f"medians of calls; crop 1 x 3 x S x S; reference: {ref} fp32")
    head = (
        f"| enhancer | crop | fp32 ms | bf16 ms | bf16/fp32 | fp32 / {ref} | max abs diff | mean abs diff |"
    )
    print(head)
    print("|" + "|".join("-" * (len(c) + 2) for c in head.strip("|").split(" | ")) + "|")
    rows: list[dict[str, Any]] = []
    for size in sizes:
        x = torch.rand(1, 3, size, size, generator=torch.Generator().manual_seed(size)) * 0.25
        measured = []
        for name, stage in stages.items():

            def call(precision: str, stage=stage, x=x) -> torch.Tensor:
                with torch.inference_mode(), autocast("cpu", precision):
                    return stage(x).float()

            repeats = args.slow_repeats if name == "darklighter" else args.repeats
            ms = interleaved_ms(
                {p: (lambda p=p, call=call: call(p)) for p in ("fp32", "bf16")}, repeats, args.warmup
            )
            diff = (call("fp32") - call("bf16")).abs()
            measured.append((name, ms["fp32"], ms["bf16"], float(diff.max()), float(diff.mean())))
        reference = next(m[1] for m in measured if m[0] == ref)
        for name, fp32, bf16, dmax, dmean in measured:
            row = {
                "enhancer": name,
                "crop": size,
                "fp32_ms": fp32,
                "bf16_ms": bf16,
                "bf16_over_fp32": bf16 / fp32,
                "fp32_over_reference": fp32 / reference,
                "max_abs_diff": dmax,
                "mean_abs_diff": dmean,
            }
            rows.append(row)
            print(
                f"| {name} | {size} | {fp32:.3f} | {bf16:.3f} | {bf16 / fp32:.3f} | {fp32 / reference:.3f} "
                f"| {dmax:.3f} | {dmean:.3f} |"
            )
    return {"reference": ref, "repeats": args.repeats, "slow_repeats": args.slow_repeats, "rows": rows}
