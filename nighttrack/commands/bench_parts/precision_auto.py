"""The bundled CGD stage with ``precision="auto"`` against the same stage in fp32, eager and with
``compile="network"``, in one process.

Builds one stage per precision (fp32, auto) and compile mode (``--compiles``, default none and
network), times one 1 x 3 x S x S crop (``--size``, RGB in [0, 1], seeded) through each, the four calls
interleaved round by round (``--repeats`` rounds after ``--warmup`` untimed calls each, which also
compile), and prints the medians, the ratios auto / fp32 (of the medians, and the median of the
per-round ratios: < 1 means auto is faster) and whether the outputs are equal. The header says what
auto resolves to on this CPU.

Usage: nighttrack bench --part precision-auto [--repeats 40] [--size 287] [--compiles none,network]
"""

from __future__ import annotations

import argparse
from typing import Any

from . import add_common_arguments

HELP = "CGD stage, precision auto against fp32, eager and compile=network"
SMOKE = ["--size", "32", "--compiles", "none", "--repeats", "1", "--warmup", "0"]

#: The compile modes the part accepts (``build_denoiser``'s ``compile``).
COMPILES = ("none", "network")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=40, warmup=2)
    parser.add_argument("--size", type=int, default=287, help="crop side in px (default 287)")
    parser.add_argument(
        "--compiles", default="none,network", help="comma-separated compile modes (default none,network)"
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    import statistics

    import torch

    from nighttrack.denoisers import build_denoiser
    from nighttrack.errors import InputContractError
    from nighttrack.precision import resolve_precision
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    compiles = [c.strip() for c in args.compiles.split(",") if c.strip()]
    bad = [c for c in compiles if c not in COMPILES]
    if bad or not compiles:
        raise InputContractError(
            f"bench --part precision-auto: --compiles takes {', '.join(COMPILES)}, got {args.compiles!r}"
        )
    if args.size < 1:
        raise InputContractError(f"bench --part precision-auto: --size must be at least 1, got {args.size}")
    resolved = resolve_precision("auto", "cpu")
    print("precision auto ->", resolved)
    stages = {}
    for comp in compiles:
        for prec in ("fp32", "auto"):
            stage = build_denoiser("cgd", precision=prec, compile=comp).eval()
            stage.check_inputs = False
            stages[f"{prec}/{comp}"] = stage
    x = torch.rand(1, 3, args.size, args.size, generator=torch.Generator().manual_seed(0))
    with torch.inference_mode():
        rounds = interleaved_rounds_ms(
            {k: (lambda stage=stage: stage(x)) for k, stage in stages.items()}, args.repeats, args.warmup
        )
        equal = {c: torch.equal(stages[f"auto/{c}"](x), stages[f"fp32/{c}"](x)) for c in compiles}
    med = {k: statistics.median(r[0] for r in rs) for k, rs in rounds.items()}
    for k, v in med.items():
        print(f"{k:<14} {v:8.3f} ms")
    out: dict[str, Any] = {"auto_resolves_to": resolved, "size": args.size, "repeats": args.repeats}
    for comp in compiles:
        of_medians = med[f"auto/{comp}"] / med[f"fp32/{comp}"]
        paired = median_ratio(rounds[f"auto/{comp}"], rounds[f"fp32/{comp}"])
        print(f"auto / fp32 (compile={comp}): {of_medians:.3f} (median of the per-round ratios {paired:.3f})")
        out[comp] = {
            "fp32_ms": med[f"fp32/{comp}"],
            "auto_ms": med[f"auto/{comp}"],
            "auto_over_fp32": of_medians,
            "auto_over_fp32_paired": paired,
            "outputs_equal": equal[comp],
        }
    same = all(equal.values())
    print("outputs equal:", same)
    out["outputs_equal"] = same
    return out
