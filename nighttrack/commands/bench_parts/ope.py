"""The vectorised OPE scorer (``score_sequences``) against a pysot-toolkit-style numpy reference, per rule
set, wall and CPU time, in one process.

One tracker is scored over a DarkTrack2021-sized set (110 sequences, 100,000 frames; the per-sequence
lengths of shared/specs/sequence_facts.csv when present and the sizes are those, else random cuts) under
every rule set. Both scorers must give identical curves ("same curves"); then their calls are timed,
interleaved round by round: medians in ms of wall and process CPU time (on a shared machine the CPU time
is the steadier figure) and the median per-round ratio reference / ours.

The reference scores sequence by sequence, with numpy per sequence and one pass per threshold
(21 + 51 + 51), the way pysot-toolkit's ``success_overlap`` / ``success_error`` do; the rule's frame-0,
repair and NaN-dropping steps are applied per sequence. The rules whose reference toolkit refuses NaN
ground truth or bad boxes (pytracking) get the same case with those filled in.

Like every command, this process keeps freed memory (``nighttrack.allocator``), which makes the
vectorised scorer 2-3x faster on its 100,000-frame arrays; ``NIGHTTRACK_KEEP_FREED_MEMORY=0`` times both
scorers with glibc's default allocator, as in a library caller's own process.

Usage: nighttrack bench --part ope [--repeats 7] [--frames 100000] [--sequences 110] [--seed 0]
"""

from __future__ import annotations

import argparse
import csv
import os
from pathlib import Path
from typing import Any

from . import add_common_arguments

HELP = "vectorised OPE scorer vs a pysot-toolkit-style numpy reference, every rule, wall and CPU"
SMOKE = ["--frames", "600", "--sequences", "4", "--repeats", "1", "--warmup", "0"]

#: DarkTrack2021's per-sequence frame counts (the project's shared specs, beside the checkout).
FACTS = Path(__file__).resolve().parents[4] / "shared" / "specs" / "sequence_facts.csv"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=7, warmup=0)
    parser.add_argument("--frames", type=int, default=100_000, help="frames in all (default 100000)")
    parser.add_argument("--sequences", type=int, default=110, help="sequences (default 110)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random case (default 0)")


def lengths(n_seq: int, n_frames: int, rng) -> list[int]:
    """DarkTrack2021's frame counts (scaled) when the facts file is there and sizes match, else random."""
    import numpy as np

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


def make_case(n: int, rng):
    """One sequence of ``n`` frames: ground truth (x, y, w, h px; 2 % NaN rows, 1 % zero rows) and a
    noisy prediction of it (1 % zero widths), the first frame nearly exact."""
    import numpy as np

    gt = np.hstack([rng.uniform(0, 1800, (n, 2)), rng.uniform(5, 200, (n, 2))])
    gt[rng.random(n) < 0.02] = np.nan
    gt[rng.random(n) < 0.01] = 0.0
    pred = gt + rng.normal(0, 15, (n, 4))
    pred[np.isnan(pred)] = 100.0
    pred[rng.random(n) < 0.01, 2] = 0.0
    pred[0] = gt[0] + [0.5, 0.5, 0, 0]
    return gt, pred


def accepted_by_pytracking(gts: list, preds: list) -> tuple[list, list]:
    """The same case without what pytracking refuses: NaN GT rows (filled) and NaN/negative boxes."""
    import numpy as np

    return (
        [np.where(np.isnan(g), 50.0, g) for g in gts],
        [np.where(np.isnan(p), 50.0, np.abs(p)) for p in preds],
    )


def reference(gts: list, preds: list, rule_name: str):
    """pysot-toolkit-style scoring: per sequence, one numpy reduction per threshold.

    Returns:
        sequences x (21 success + 51 precision + 51 normalised precision) array.
    """
    import numpy as np

    from nighttrack.ope import (
        NORM_PRECISION_THRESHOLDS,
        PRECISION_THRESHOLDS,
        PYSOT_NORM_EPS,
        SUCCESS_THRESHOLDS,
        centres,
        iou_xywh,
        valid_mask,
    )
    from nighttrack.rules import get_rule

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


def ours(gts: list, preds: list, rule_name: str):
    """The vectorised scorer's curves in the reference's layout (sequences x 123)."""
    import numpy as np

    from nighttrack.benchmarks import score_sequences

    c = score_sequences(gts, preds, rule_name)
    return np.hstack([c.success, c.precision, c.norm_precision])


def run(args: argparse.Namespace) -> dict[str, Any]:
    import statistics
    import time

    import numpy as np

    from nighttrack.benchmarks import list_rules, score_sequences
    from nighttrack.errors import InputContractError
    from nighttrack.rules import get_rule
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    if args.sequences < 1 or args.frames < 2 * args.sequences:
        raise InputContractError(
            f"bench --part ope: --frames ({args.frames}) must be at least 2 x --sequences ({args.sequences})"
        )
    rng = np.random.default_rng(args.seed)
    gts_all, preds_all = (
        list(x) for x in zip(*(make_case(n, rng) for n in lengths(args.sequences, args.frames, rng)))
    )
    n_frames = sum(len(g) for g in gts_all)
    print(f"{len(gts_all)} sequences, {n_frames} frames, median of {args.repeats} runs")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; times in ms (wall / CPU)")
    print(f"{'rule':<14} {'vectorised':>15} {'reference':>17} {'ratio':>13}  same curves")
    rows: dict[str, Any] = {}
    with np.errstate(invalid="ignore", divide="ignore"):
        for rule in list_rules():
            if get_rule(rule).nan_gt == "error" or get_rule(rule).bad_prediction == "error":
                gts, preds = accepted_by_pytracking(gts_all, preds_all)
            else:
                gts, preds = gts_all, preds_all
            same = bool(np.array_equal(ours(gts, preds, rule), reference(gts, preds, rule)))
            rounds = interleaved_rounds_ms(
                {
                    "ours": lambda r=rule, g=gts, p=preds: score_sequences(g, p, r),
                    "reference": lambda r=rule, g=gts, p=preds: reference(g, p, r),
                },
                args.repeats,
                args.warmup,
                (time.perf_counter, time.process_time),
            )
            med = {k: [statistics.median(col) for col in zip(*v)] for k, v in rounds.items()}
            ratio = [median_ratio(rounds["reference"], rounds["ours"], clock) for clock in (0, 1)]
            (vw, vc), (rw, rc) = med["ours"], med["reference"]
            print(
                f"{rule:<14} {vw:7.1f} / {vc:5.1f} {rw:8.1f} / {rc:6.1f}"
                f" {ratio[0]:5.1f}x / {ratio[1]:4.1f}x  {same}"
            )
            rows[rule] = {
                "ours_wall_ms": vw,
                "ours_cpu_ms": vc,
                "reference_wall_ms": rw,
                "reference_cpu_ms": rc,
                "ratio_wall": ratio[0],
                "ratio_cpu": ratio[1],
                "same_curves": same,
            }
    return {
        "sequences": len(gts_all),
        "frames": n_frames,
        "repeats": args.repeats,
        "warmup": args.warmup,
        "seed": args.seed,
        "load_average": os.getloadavg()[0],
        "rules": rows,
    }
