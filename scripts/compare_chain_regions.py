"""The chain on a CF tracker's search window against the chain on the whole frame: the same runs
(same tracker, same stages) from two results roots, paired over sequences.

For each run name given, prints Succ. (AUC) and Prec. (P@20) of the window runs and of the frame runs,
the frame runs' gain over the window runs in % with its 95 % paired bootstrap interval over sequences,
and the median tracker time per frame of each (from the results' ``*_time.txt``, so measured at
different moments on a shared machine: compare times with ``nighttrack bench`` instead).

Example::

    python scripts/compare_chain_regions.py runs/sd-heldout-s2027 runs/cf/window runs/cf/frame \\
        csrt+dce csrt+dce+cgd --sequences animal1 animal16 --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("benchmark", help="benchmark folder or name")
    parser.add_argument("window", type=Path, help="results root of the window runs")
    parser.add_argument("frame", type=Path, help="results root of the whole-frame runs")
    parser.add_argument("runs", nargs="+", help="run names present in both roots")
    parser.add_argument("--sequences", nargs="+", default=None, help="only these sequences")
    parser.add_argument("--rule", default="pysot")
    parser.add_argument("--bootstrap", type=int, default=10_000)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)

    from nighttrack.benchmarks import evaluate_tracker, load_benchmark

    from nighttrack.bootstrap import paired_bootstrap
    from nighttrack.reports.compare import gain_percent

    bench = load_benchmark(args.benchmark)
    if args.sequences:
        bench = replace(bench, sequences=[bench[s] for s in args.sequences])
    rows = []
    for run in args.runs:
        evs = {k: evaluate_tracker(bench, root, run, args.rule, False, True) for k, root in
               (("window", args.window), ("frame", args.frame))}  # fmt: skip
        row = {"run": run, "sequences": len(bench)}
        for key, score in (("succ", "success_auc"), ("prec", "precision_20")):
            w, f = (getattr(evs[k], score) for k in ("window", "frame"))
            seq = {k: {n: s[score] for n, s in evs[k].sequence_scores().items()} for k in evs}
            ci = paired_bootstrap(seq["window"], seq["frame"], args.bootstrap, 0, 0.95, what=f"{score} {run}")
            row[key] = {"window": w, "frame": f, "gain": gain_percent(w, f), "ci": ci.to_dict()}
        for k, root in (("window", args.window), ("frame", args.frame)):
            times = []
            for s in bench.sequences:
                path = root / bench.name / run / f"{s.name}_time.txt"
                times += [float(v) for v in path.read_text().split()[1:]]  # frame 0 is the init
            row[f"ms_{k}"] = 1000 * float(np.median(times))
        rows.append(row)
        s, p = row["succ"], row["prec"]
        print(
            f"{run}: Succ. window {s['window']:.3f} frame {s['frame']:.3f} ({s['gain']:+.2f} % "
            f"[{s['ci']['low']:+.1f}, {s['ci']['high']:+.1f}]); Prec. window {p['window']:.3f} frame "
            f"{p['frame']:.3f} ({p['gain']:+.2f} % [{p['ci']['low']:+.1f}, {p['ci']['high']:+.1f}]); "
            f"median ms per frame window {row['ms_window']:.1f}, frame {row['ms_frame']:.1f} "
            f"({len(bench)} seq.)"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
