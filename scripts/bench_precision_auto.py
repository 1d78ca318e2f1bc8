"""precision auto against fp32 for the bundled CGD stage, eager and compile=network, in one process.

Builds four stages (fp32 / auto x compile none / network), times one 1 x 3 x 287 x 287 crop through each,
interleaved round by round (``--rounds`` after a warm-up that also compiles), and prints the medians, the
ratios auto / fp32 (of the medians, and the median of the per-round ratios) and whether the outputs are
equal. The header says what auto resolves to on this CPU.

Usage: ``.venv/bin/python scripts/bench_precision_auto.py [--rounds 40]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--size", type=int, default=287)
    args = parser.parse_args()
    torch.set_num_threads(1)
    from nighttrack.denoisers import build_denoiser
    from nighttrack.precision import cpu_info, resolve_precision

    print(cpu_info().header(1))
    print("precision auto ->", resolve_precision("auto", "cpu"))
    stages = {}
    for comp in ("none", "network"):
        for prec in ("fp32", "auto"):
            stage = build_denoiser("cgd", precision=prec, compile=comp).eval()
            stage.check_inputs = False
            stages[f"{prec}/{comp}"] = stage
    x = torch.rand(1, 3, args.size, args.size, generator=torch.Generator().manual_seed(0))
    times: dict[str, list[float]] = {k: [] for k in stages}
    with torch.inference_mode():
        for stage in stages.values():
            stage(x)
            stage(x)
        for _ in range(args.rounds):
            for k, stage in stages.items():
                tic = time.perf_counter()
                stage(x)
                times[k].append(time.perf_counter() - tic)
        med = {k: 1000 * statistics.median(v) for k, v in times.items()}
        for k, v in med.items():
            print(f"{k:<14} {v:8.3f} ms")
        for comp in ("none", "network"):
            paired = [a / b for a, b in zip(times[f"auto/{comp}"], times[f"fp32/{comp}"])]
            print(
                f"auto / fp32 (compile={comp}): {med[f'auto/{comp}'] / med[f'fp32/{comp}']:.3f} "
                f"(median of the per-round ratios {statistics.median(paired):.3f})"
            )
        same = all(torch.equal(stages[f"auto/{c}"](x), stages[f"fp32/{c}"](x)) for c in ("none", "network"))
        print("outputs equal:", same)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
