"""Speed of each enhancer on tracker crops: ms per 127x127 (template) and 287x287 (search) crop.

For every enhancer and crop size: the median of ``--repeats`` timed runs in fp32 and in bf16 (CPU
autocast; AMX where the CPU has it), the bf16/fp32 time ratio, the ratio to the reference run
(``--reference``, default ``dce`` in fp32, same size, same process) and the largest and mean absolute
output difference between the two precisions. DCE++ uses the bundled weights; SCT and DarkLighter have
random weights (speed does not depend on them; the precision difference does a little).

Example:
    .venv/bin/python scripts/bench_enhancers.py --repeats 5
"""

from __future__ import annotations

import argparse

import torch

from nighttrack.timing import median_ms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--enhancers", default="none,gamma,clahe,dce,sct,darklighter")
    parser.add_argument("--sizes", default="127,287")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--slow-repeats", type=int, default=3, help="repeats for darklighter (seconds per run)"
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--reference", default="dce", help="enhancer whose fp32 time is the reference (1.000)"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    import logging

    logging.basicConfig(level=logging.ERROR)
    from nighttrack.enhancers import build_enhancer

    from nighttrack.precision import autocast

    torch.manual_seed(0)
    sizes = [int(s) for s in args.sizes.split(",")]
    names = args.enhancers.split(",")
    from nighttrack.precision import cpu_info

    print(f"{cpu_info().header(args.threads)}; medians of runs; crop 1 x 3 x S x S")
    ref = args.reference
    head = (
        f"| enhancer | crop | fp32 ms | bf16 ms | bf16/fp32 | fp32 / {ref} | max abs diff | mean abs diff |"
    )
    print(head)
    print("|" + "|".join("-" * (len(c) + 2) for c in head.strip("|").split(" | ")) + "|")
    for size in sizes:
        x = torch.rand(1, 3, size, size, generator=torch.Generator().manual_seed(size)) * 0.25
        rows = []
        for name in names:
            stage = (
                build_enhancer(name, weights="random")
                if name in ("dce", "sct", "darklighter")
                else build_enhancer(name)
            )
            repeats = args.slow_repeats if name == "darklighter" else args.repeats

            def run(t, precision, stage=stage):
                with torch.inference_mode(), autocast("cpu", precision):
                    return stage(t).float()

            fp32 = median_ms(lambda run=run, x=x: run(x, "fp32"), repeats, warmup=2)
            bf16 = median_ms(lambda run=run, x=x: run(x, "bf16"), repeats, warmup=2)
            diff = (run(x, "fp32") - run(x, "bf16")).abs()
            rows.append((name, fp32, bf16, float(diff.max()), float(diff.mean())))
        reference = next((r[1] for r in rows if r[0] == args.reference), rows[0][1])
        for name, fp32, bf16, dmax, dmean in rows:
            print(
                f"| {name} | {size} | {fp32:.3f} | {bf16:.3f} | {bf16 / fp32:.3f} | {fp32 / reference:.3f} "
                f"| {dmax:.3f} | {dmean:.3f} |"
            )


if __name__ == "__main__":
    main()
