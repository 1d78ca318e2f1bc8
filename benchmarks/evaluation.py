"""Scoring one tracker's results folder against a benchmark: length policy, per-sequence and per-attribute."""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError, NightTrackError
from nighttrack.ope import (
    NORM_PRECISION_THRESHOLDS,
    PRECISION_INDEX,
    PRECISION_THRESHOLDS,
    SUCCESS_THRESHOLDS,
    Curves,
    rule_violation,
    score_sequences,
)
from nighttrack.results import list_result_sequences, read_results, read_times, tracker_dir
from nighttrack.rules import Rule, get_rule

from .benchmark import Benchmark

log = logging.getLogger(__name__)

#: Pseudo-attribute name for the whole benchmark (as pysot names it): the scores over every sequence.
ALL = "ALL"


def match_length(
    pred: np.ndarray, n_gt: int, pad: bool = False, source: str = "results", fill: float = float("nan")
) -> np.ndarray:
    """Apply the length-mismatch policy (spec §3.6) to one prediction array.

    A longer prediction is cut to the ground truth's ``n_gt`` rows with a warning. A shorter one raises
    :class:`DataFormatError` unless ``pad``, which appends rows of ``fill`` (the rule's ``pad_value``: NaN
    rows score as misses, and ``otb-matlab``'s repair gives them the previous box as that toolkit does for
    NaN predictions; pytracking pads zeros, which its repair also carries over).
    """
    n = len(pred)
    if n == n_gt:
        return pred
    if n > n_gt:
        log.warning("%s: %d result lines for %d ground-truth rows; extra lines cut", source, n, n_gt)
        return pred[:n_gt]
    if not pad:
        raise DataFormatError(
            f"{source}: {n} result lines for {n_gt} ground-truth rows (use --pad to pad with NaN rows)"
        )
    log.warning("%s: %d result lines for %d ground-truth rows; padded with %s", source, n, n_gt, fill)
    return np.vstack([pred, np.full((n_gt - n, 4), fill)])


@dataclass
class TrackerEval:
    """One tracker's OPE scores on one benchmark under one rule set.

    Attributes:
        tracker: tracker name (its results folder).
        benchmark: benchmark name.
        rule: rule-set name.
        sequences: scored sequence names (benchmark order).
        curves: per-sequence :class:`~nighttrack.ope.Curves`.
        time_s: total seconds over the sequences with a time file (0 when none).
        timed_frames: frames counted in ``time_s``.
        attributes: sequence name -> attribute flags (copied from the benchmark).
        warnings: messages about skipped or cut sequences.
    """

    tracker: str
    benchmark: str
    rule: str
    sequences: list[str]
    curves: Curves
    time_s: float = 0.0
    timed_frames: int = 0
    attributes: dict[str, dict[str, bool]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def success_curve(self) -> np.ndarray:
        """21 success rates, mean over sequences (equal weight per sequence)."""
        return self.curves.success.mean(axis=0) if len(self.sequences) else np.zeros(21)

    @property
    def precision_curve(self) -> np.ndarray:
        """51 precision values at 0..50 px, mean over sequences."""
        return self.curves.precision.mean(axis=0) if len(self.sequences) else np.zeros(51)

    @property
    def norm_precision_curve(self) -> np.ndarray:
        """51 normalised-precision values at k/100, mean over sequences."""
        return self.curves.norm_precision.mean(axis=0) if len(self.sequences) else np.zeros(51)

    @property
    def success_auc(self) -> float:
        """Success AUC: the mean of the 21 success rates (not a trapezoid)."""
        return float(self.success_curve.mean())

    @property
    def precision_20(self) -> float:
        """Precision at 20 px (index 20 of the precision curve)."""
        return float(self.precision_curve[PRECISION_INDEX])

    @property
    def norm_precision_20(self) -> float:
        """Normalised precision at 0.20 (index 20)."""
        return float(self.norm_precision_curve[PRECISION_INDEX])

    @property
    def frames(self) -> int:
        """Frames scored (denominators summed)."""
        return int(self.curves.frames.sum())

    @property
    def fps(self) -> float | None:
        """Frames per second over the timed sequences, or ``None`` without time files."""
        return self.timed_frames / self.time_s if self.time_s > 0 else None

    def sequence_scores(self) -> dict[str, dict[str, float]]:
        """Per sequence: ``success_auc``, ``precision_20``, ``norm_precision_20``, ``frames``."""
        c = self.curves
        return {
            name: {
                "success_auc": float(c.success[i].mean()),
                "precision_20": float(c.precision[i, PRECISION_INDEX]),
                "norm_precision_20": float(c.norm_precision[i, PRECISION_INDEX]),
                "frames": int(c.frames[i]),
            }
            for i, name in enumerate(self.sequences)
        }

    def subset(self, names: list[str]) -> TrackerEval:
        """The same scores restricted to ``names`` (e.g. the sequences of one attribute)."""
        wanted = set(names)
        idx = [i for i, n in enumerate(self.sequences) if n in wanted]
        c = self.curves
        curves = Curves(c.success[idx], c.precision[idx], c.norm_precision[idx], c.frames[idx])
        return TrackerEval(
            self.tracker,
            self.benchmark,
            self.rule,
            [self.sequences[i] for i in idx],
            curves,
            0.0,
            0,
            {n: self.attributes.get(n, {}) for n in names if n in wanted},
        )

    def attribute(self, name: str) -> TrackerEval:
        """Scores over the sequences whose flag ``name`` is set."""
        return self.subset([s for s in self.sequences if self.attributes.get(s, {}).get(name, False)])


#: Separator between a benchmark's name and a sequence's in pooled scores (``sd-heldout-s2028/car1``).
POOL_SEPARATOR = "/"


def pool_evals(
    evals: list[TrackerEval], name: str | None = None, prefixes: list[str] | None = None
) -> TrackerEval:
    """One tracker's scores on several benchmarks as one set of sequences, each weighted equally.

    The pooled success AUC and P@20 are the means over all the benchmarks' sequences together (a
    benchmark of 160 sequences weighs four times one of 40), which is what a paired bootstrap over the
    pooled sequences resamples. Sequence names become ``<benchmark>/<sequence>`` so that two splits may
    hold sequences of the same name; attributes and warnings follow them.

    Args:
        evals: the same tracker's :class:`TrackerEval` on each benchmark, under one rule set.
        name: the pooled benchmark's name (default: the names joined by ``+``).
        prefixes: the sequence-name prefix of each eval (default its benchmark's name); a daylight copy
            ``<name>-day`` is given its night benchmark's, so that its sequences pair with the night ones.
    Raises:
        InputContractError: no evals, rule sets that differ, a prefix given twice, or a number of
            prefixes other than that of the evals.
    """
    if not evals:
        raise InputContractError("pool_evals: no evaluations to pool")
    rules = sorted({ev.rule for ev in evals})
    if len(rules) > 1:
        raise InputContractError(f"pool_evals: the evaluations use different rule sets ({', '.join(rules)})")
    benches = [ev.benchmark for ev in evals]
    prefixes = list(benches if prefixes is None else prefixes)
    if len(prefixes) != len(evals):
        raise InputContractError(f"pool_evals: {len(prefixes)} prefixes for {len(evals)} evaluations")
    twice = sorted({b for b in prefixes if prefixes.count(b) > 1})
    if twice:
        raise InputContractError(f"pool_evals: benchmark {twice[0]} given twice (pool distinct benchmarks)")
    prefixed = [[f"{p}{POOL_SEPARATOR}{s}" for s in ev.sequences] for p, ev in zip(prefixes, evals)]

    def stack(part: str, width: int) -> np.ndarray:  # an empty benchmark's curves may be 1-d
        return np.concatenate([np.asarray(getattr(ev.curves, part)).reshape(-1, width) for ev in evals])

    curves = Curves(
        stack("success", len(SUCCESS_THRESHOLDS)),
        stack("precision", len(PRECISION_THRESHOLDS)),
        stack("norm_precision", len(NORM_PRECISION_THRESHOLDS)),
        stack("frames", 1)[:, 0],
    )
    attributes = {
        p: ev.attributes.get(s, {}) for ev, names in zip(evals, prefixed) for s, p in zip(ev.sequences, names)
    }
    return TrackerEval(
        evals[0].tracker,
        name or "+".join(prefixes),
        rules[0],
        [p for names in prefixed for p in names],
        curves,
        float(sum(ev.time_s for ev in evals)),
        int(sum(ev.timed_frames for ev in evals)),
        attributes,
        [w for ev in evals for w in ev.warnings],
    )


def _stale(folder: Path) -> set[str]:
    """Sequences whose results files in ``folder`` an interrupted ``--overwrite`` has not replaced yet
    (another chain's; see :func:`nighttrack.manifest.write_manifest`); none when there is no readable
    manifest."""
    from nighttrack.manifest import stale_sequences

    try:
        return stale_sequences(folder)
    except NightTrackError:
        return set()


def _guard(skip_bad: bool, warnings: list[str], exc: NightTrackError) -> None:
    if not skip_bad:
        raise exc
    log.warning("%s (skipped)", exc)
    warnings.append(str(exc))


def evaluate_tracker(
    benchmark: Benchmark,
    results_root: str | os.PathLike,
    tracker_name: str,
    rule: str | Rule = "pysot",
    pad: bool = False,
    skip_bad: bool = False,
) -> TrackerEval:
    """Score ``<results_root>/<benchmark.name>/<tracker_name>/*.txt`` against ``benchmark``.

    Args:
        benchmark: from :func:`~nighttrack.benchmarks.load_benchmark`.
        results_root: the results root (or directly the benchmark's results folder).
        tracker_name: the tracker's folder name.
        rule: rule set (``pysot``, ``pysot-toolkit``, ``got10k-otb``, ``got10k-uav``, ``otb-matlab``,
            ``pytracking``, ``pytracking-uav``).
        pad: pad a shorter result (rows of the rule's ``pad_value``: NaN, or 0 for pytracking) instead
            of raising.
        skip_bad: warn and skip a sequence whose results are missing or malformed, and results files of
            sequences the benchmark does not have, instead of raising.

    Raises:
        MissingDataError: no results folder, or a sequence without a results file.
        DataFormatError: a malformed line (file and line named), a short file, an unknown sequence.
    """
    rule = get_rule(rule)
    folder = Path(tracker_dir(results_root, benchmark.name, tracker_name))
    warnings: list[str] = []
    for extra in sorted(set(list_result_sequences(folder)) - set(benchmark.names())):
        _guard(
            skip_bad,
            warnings,
            DataFormatError(
                f"{folder / (extra + '.txt')}: results for unknown sequence '{extra}' "
                f"(not in benchmark {benchmark.name})"
            ),
        )
    names, gts, preds = [], [], []
    time_s, timed = 0.0, 0
    stale = _stale(folder)
    for seq in benchmark.sequences:
        path = folder / f"{seq.name}.txt"
        try:
            if not path.is_file():
                raise MissingDataError(f"{path}: no results for sequence '{seq.name}'")
            if seq.name in stale:
                raise DataFormatError(
                    f"{path}: left by the chain run before an interrupted --overwrite (listed as stale in "
                    "manifest.json); rerun eval to replace it"
                )
            pred = match_length(read_results(path), len(seq.groundtruth), pad, str(path), rule.pad_value)
            problem = rule_violation(seq.groundtruth, pred, rule)
            if problem:
                raise DataFormatError(f"{path}: {problem}")
            times = read_times(path)
        except NightTrackError as exc:
            _guard(skip_bad, warnings, exc)
            continue
        names.append(seq.name)
        gts.append(seq.groundtruth)
        preds.append(pred)
        if times is not None and len(times):
            positive = times[times > 0]
            time_s += float(positive.sum())
            timed += len(positive)
    curves = score_sequences(gts, preds, rule)
    attrs = {s.name: dict(s.attributes) for s in benchmark.sequences if s.name in set(names)}
    return TrackerEval(tracker_name, benchmark.name, rule.name, names, curves, time_s, timed, attrs, warnings)
