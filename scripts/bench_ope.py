"""Time the vectorised OPE scorer against a pysot-toolkit-style numpy reference, same process.

Scores one tracker over a DarkTrack2021-sized set (110 sequences, 100,000 frames; the per-sequence
lengths of shared/specs/sequence_facts.csv when present, else random) for each rule set, checks that
both give the same curves, and prints medians of several runs and the speed-up ratio.

The reference scores sequence by sequence, with numpy per sequence and one Python pass per threshold
(21 + 51 + 51), the way pysot-toolkit's ``success_overlap`` / ``success_error`` do; the rule's frame-0,
repair and NaN-dropping steps are applied per sequence.

Usage: .venv/bin/python scripts/bench_ope.py [--runs 7] [--frames 100000] [--sequences 110]
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from nighttrack.benchmarks import list_rules, score_sequences  # noqa: E402

from nighttrack.ope import (  # noqa: E402
    NORM_PRECISION_THRESHOLDS,
    PRECISION_THRESHOLDS,
    PYSOT_NORM_EPS,
    SUCCESS_THRESHOLDS,
    centres,
    iou_xywh,
    valid_mask,
)
from nighttrack.rules import get_rule  # noqa: E402

FACTS = Path(__file__).resolve().parents[2] / "shared" / "specs" / "sequence_facts.csv"


def lengths(n_seq: int, n_frames: int, rng: np.random.Generator) -> list[int]:
    """DarkTrack2021's frame counts (scaled) when the facts file is there and sizes match, else random."""
    if FACTS.is_file() and (n_seq, n_frames) == (110, 100_000):
        with open(FACTS, newline="") as f:
            counts = [
                int(r["n_frames_sct_results"]) for r in csv.DictReader(f) if r["dataset"] == "DarkTrack2021"
            ]
        if len(counts) == n_seq:
            scale = n_frames / sum(counts)
            out = [max(2, round(c * scale)) for c in counts]
            out[-1] += n_frames - sum(out)
            return out
    cuts = np.sort(rng.choice(np.arange(1, n_frames), n_seq - 1, replace=False))
    return np.diff(np.concatenate(([0], cuts, [n_frames]))).tolist()


def make_case(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    gt = np.hstack([rng.uniform(0, 1800, (n, 2)), rng.uniform(5, 200, (n, 2))])
    gt[rng.random(n) < 0.02] = np.nan
    gt[rng.random(n) < 0.01] = 0.0
    pred = gt + rng.normal(0, 15, (n, 4))
    pred[np.isnan(pred)] = 100.0
    pred[rng.random(n) < 0.01, 2] = 0.0
    pred[0] = gt[0] + [0.5, 0.5, 0, 0]
    return gt, pred


def accepted_by_pytracking(gts: list[np.ndarray], preds: list[np.ndarray]) -> tuple[list, list]:
    """The same case without what pytracking refuses: NaN GT rows (filled) and NaN/negative boxes."""
    return (
        [np.where(np.isnan(g), 50.0, g) for g in gts],
        [np.where(np.isnan(p), 50.0, np.abs(p)) for p in preds],
    )


def reference(gts: list[np.ndarray], preds: list[np.ndarray], rule_name: str) -> np.ndarray:
    """pysot-toolkit-style scoring: per sequence, one numpy reduction per threshold."""
    rule = get_rule(rule_name)
    rows = []
    for gt, pred in zip(gts, preds):
        pred = pred.copy()
        if rule.frame0 == "groundtruth":
            pred[0] = gt[0]
        if rule.repair == "carry_previous":
            for i in range(1, len(pred)):
                r = pred[i]
                if (r[2] <= 0 or r[3] <= 0 or np.isnan(r).all()) and not np.isnan(gt[i]).any():
                    pred[i] = pred[i - 1]
        elif rule.repair == "carry_zero_size":
            for i in range(1, len(pred)):
                if pred[i, 2] == 0 or pred[i, 3] == 0:
                    pred[i] = pred[i - 1]
        if rule.drop_nan_gt:
            keep = ~np.isnan(gt).any(axis=1)
            gt, pred = gt[keep], pred[keep]
        n = max(len(gt), 1)
        iou = np.ones(len(gt)) * -1
        m = valid_mask(gt, rule.success_mask)
        iou[m] = iou_xywh(gt[m], pred[m], clip=rule.clip_iou, union_eps=rule.union_eps)
        success = [np.sum(iou > t) / n for t in SUCCESS_THRESHOLDS]
        pm = valid_mask(gt, rule.precision_mask)
        dist = np.ones(len(gt)) * -1
        dist[pm] = np.sqrt(np.sum((centres(gt[pm]) - centres(pred[pm])) ** 2, axis=1))
        if rule.invalid_precision == "miss":
            dist[~pm] = np.inf
        precision = [np.sum(dist <= t) / n for t in PRECISION_THRESHOLDS]
        if rule.norm_precision == "pysot":
            size = gt[:, 2:] + PYSOT_NORM_EPS
            gc, pc = centres(gt) / size, centres(pred) / size
            with np.errstate(invalid="ignore"):
                nm = (gc > 0).all(axis=1) if rule.precision_mask == "centre_positive" else pm
        elif rule.norm_precision == "got10k":
            size = np.maximum(gt[:, 2:], 1.0)
            gc, pc = centres(gt) / size, centres(pred) / size
            nm = pm
        else:
            size = gt[:, 2:]
            gc, pc = centres(gt) / size, centres(pred) / size
            nm = pm
        nd = np.ones(len(gt)) * -1
        nd[nm] = np.sqrt(np.sum((gc[nm] - pc[nm]) ** 2, axis=1))
        if rule.invalid_precision == "miss":
            nd[~nm] = np.inf
        norm = [np.sum(nd <= t) / n for t in NORM_PRECISION_THRESHOLDS]
        rows.append(np.concatenate([success, precision, norm]))
    return np.array(rows)


def median_times(fn, runs: int) -> tuple[float, float]:
    """Median wall-clock and median process CPU time of ``runs`` calls, in seconds.

    On a shared machine the CPU time is the steadier number (it excludes time spent preempted).
    """
    wall, cpu = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--sequences", type=int, default=110)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    gts, preds = zip(*(make_case(n, rng) for n in lengths(args.sequences, args.frames, rng)))
    gts_all, preds_all = list(gts), list(preds)
    from nighttrack.precision import cpu_info

    print(cpu_info().header())
    print(f"{len(gts)} sequences, {sum(len(g) for g in gts)} frames, median of {args.runs} runs")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; times in ms (wall / CPU)")
    print(f"{'rule':<14} {'vectorised':>15} {'reference':>17} {'ratio':>13}  same curves")
    with np.errstate(invalid="ignore", divide="ignore"):
        for rule in list_rules():
            if get_rule(rule).nan_gt == "error" or get_rule(rule).bad_prediction == "error":
                gts, preds = accepted_by_pytracking(gts_all, preds_all)
            else:
                gts, preds = gts_all, preds_all
            c = score_sequences(gts, preds, rule)
            ours = np.hstack([c.success, c.precision, c.norm_precision])
            same = bool(np.array_equal(ours, reference(gts, preds, rule)))
            (vw, vc) = median_times(lambda r=rule, g=gts, p=preds: score_sequences(g, p, r), args.runs)
            (rw, rc) = median_times(lambda r=rule, g=gts, p=preds: reference(g, p, r), args.runs)
            print(
                f"{rule:<14} {vw * 1e3:7.1f} / {vc * 1e3:5.1f} {rw * 1e3:8.1f} / {rc * 1e3:6.1f}"
                f" {rw / vw:5.1f}x / {rc / vc:4.1f}x  {same}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
