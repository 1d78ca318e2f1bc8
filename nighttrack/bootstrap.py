"""Paired bootstrap over sequences: confidence intervals for a variant's gain over a base.

Both trackers are scored on the same sequences; a resample draws ``N`` sequences with replacement (the
same draw for both, hence *paired*) and recomputes the statistic on it. The statistics are the relative
gain ``Δ% = (mean(variant) - mean(base)) / mean(base) * 100`` (the CGDenoiser paper's Δ, here from
full-precision per-sequence scores) and the absolute difference ``mean(variant) - mean(base)``. The
interval is the percentile interval of the resampled statistics (Efron & Tibshirani, ch. 13).

Pure functions of NumPy arrays; vectorised through one ``B x N`` index matrix.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from nighttrack.errors import InputContractError

#: Resamples drawn by default.
DEFAULT_RESAMPLES = 10_000
#: Two-sided confidence level of the interval by default.
DEFAULT_LEVEL = 0.95


@dataclass(frozen=True)
class PairedBootstrap:
    """A variant against a base over the same ``n`` sequences.

    Attributes:
        estimate: Δ% on the data, ``(mean(variant) - mean(base)) / mean(base) * 100`` (percent; ``nan``
            when ``mean(base) == 0``).
        low, high: the percentile interval of Δ% at ``level`` (percent; ``nan`` when undefined).
        diff: ``mean(variant) - mean(base)`` on the data (the scores' unit, e.g. AUC in [0, 1]).
        diff_low, diff_high: the percentile interval of the difference.
        p_positive: fraction of resamples whose difference is > 0, in [0, 1] (a one-sided p-like number:
            near 1 the variant is better on almost every resample, near 0 worse, 0.5 undecided).
        resamples: ``B``, the number of resamples (0: no interval, bounds ``nan``).
        n: sequences.
        level: the two-sided confidence level, in (0, 1).
        seed: the seed of the index matrix.
    """

    estimate: float
    low: float
    high: float
    diff: float
    diff_low: float
    diff_high: float
    p_positive: float
    resamples: int
    n: int
    level: float
    seed: int | None

    def to_dict(self) -> dict:
        """JSON-ready (``nan`` becomes ``None``)."""
        return {
            k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in asdict(self).items()
        }

    def interval_text(self, decimals: int = 1) -> str:
        """``[+3.1, +14.2]`` (Δ% bounds), or ``[-]`` when undefined."""
        if not (np.isfinite(self.low) and np.isfinite(self.high)):
            return "[-]"
        return f"[{self.low:+.{decimals}f}, {self.high:+.{decimals}f}]"


def record_interval_text(record: Mapping | None, decimals: int = 1) -> str:
    """``[+3.1, +14.2]`` from a :meth:`PairedBootstrap.to_dict` record, ``""`` when there is none or its
    bounds are undefined (the tables' and the HTML report's form of an interval)."""
    if not record or record.get("low") is None or record.get("high") is None:
        return ""
    return f"[{record['low']:+.{decimals}f}, {record['high']:+.{decimals}f}]"


def record_cell_text(record: Mapping | None, decimals: int = 2, interval_decimals: int = 1) -> str:
    """A table cell of an effect: ``+8.77 [+3.1, +14.2]`` from a :meth:`PairedBootstrap.to_dict` record
    (``+8.77`` when its interval is undefined), ``-`` when there is no record or no estimate."""
    if not record or record.get("estimate") is None:
        return "-"
    return f"{record['estimate']:+.{decimals}f} {record_interval_text(record, interval_decimals)}".rstrip()


def align_scores(
    base: Mapping[str, float], variant: Mapping[str, float], what: str = "scores"
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Per-sequence scores of two trackers as aligned arrays: ``(names, base, variant)``, names sorted.

    Raises:
        InputContractError: the two sets of sequence names differ (the message names a few of each side).
    """
    only_base = sorted(set(base) - set(variant))
    only_variant = sorted(set(variant) - set(base))
    if only_base or only_variant:

        def few(names: list[str]) -> str:
            return ", ".join(names[:3]) + (f" (+{len(names) - 3} more)" if len(names) > 3 else "") or "-"

        raise InputContractError(
            f"paired bootstrap of {what}: the sequence sets differ; only in the base: {few(only_base)}; "
            f"only in the variant: {few(only_variant)} (score both on the same sequences)"
        )
    names = sorted(base)
    return (
        names,
        np.array([base[n] for n in names], dtype=np.float64),
        np.array([variant[n] for n in names], dtype=np.float64),
    )


def resample_indices(n: int, resamples: int = DEFAULT_RESAMPLES, seed: int | None = 0) -> np.ndarray:
    """The ``resamples x n`` index matrix: row ``b`` holds the sequences of resample ``b`` (with replacement).

    The same ``(n, resamples, seed)`` gives the same matrix (``np.random.default_rng(seed)``).
    """
    if n < 1 or resamples < 0:
        raise InputContractError(
            f"bootstrap: n >= 1 sequences and resamples >= 0 expected, got {n}, {resamples}"
        )
    return np.random.default_rng(seed).integers(0, n, size=(resamples, n))


def _relative(base_mean: np.ndarray, variant_mean: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(base_mean != 0, (variant_mean - base_mean) / base_mean * 100.0, np.nan)


def _interval(values: np.ndarray, level: float) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    if not len(finite):
        return float("nan"), float("nan")
    alpha = (1.0 - level) / 2.0 * 100.0
    low, high = np.percentile(finite, [alpha, 100.0 - alpha])
    return float(low), float(high)


def bootstrap_from_indices(
    base: np.ndarray,
    variant: np.ndarray,
    indices: np.ndarray,
    level: float = DEFAULT_LEVEL,
    seed: int | None = None,
) -> PairedBootstrap:
    """:class:`PairedBootstrap` of aligned per-sequence arrays over a given ``B x N`` index matrix."""
    base = np.asarray(base, dtype=np.float64)
    variant = np.asarray(variant, dtype=np.float64)
    if base.ndim != 1 or base.shape != variant.shape or not len(base):
        raise InputContractError(
            "bootstrap: two 1-D arrays of the same non-zero length expected, "
            f"got {base.shape} and {variant.shape}"
        )
    if not 0.0 < level < 1.0:
        raise InputContractError(f"bootstrap: level in (0, 1) expected, got {level}")
    b_mean, v_mean = base.mean(), variant.mean()
    estimate = float(_relative(np.asarray(b_mean), np.asarray(v_mean)))
    diff = float(v_mean - b_mean)
    nan = float("nan")
    if indices.shape[0] == 0:
        return PairedBootstrap(estimate, nan, nan, diff, nan, nan, nan, 0, len(base), level, seed)
    rb, rv = base[indices].mean(axis=1), variant[indices].mean(axis=1)
    rel, d = _relative(rb, rv), rv - rb
    low, high = _interval(rel, level)
    d_low, d_high = _interval(d, level)
    return PairedBootstrap(
        estimate, low, high, diff, d_low, d_high, float(np.mean(d > 0)), int(indices.shape[0]), len(base),
        level, seed,
    )  # fmt: skip


def paired_bootstrap_arrays(
    base: Sequence[float] | np.ndarray,
    variant: Sequence[float] | np.ndarray,
    resamples: int = DEFAULT_RESAMPLES,
    seed: int | None = 0,
    level: float = DEFAULT_LEVEL,
) -> PairedBootstrap:
    """Paired bootstrap of two arrays already aligned by sequence (element ``i`` is the same sequence).

    Args:
        base, variant: per-sequence scores (e.g. success AUC or P@20 in [0, 1]), same length ``N >= 1``.
        resamples: ``B`` (default 10,000; 0 gives the point estimates only).
        seed: seed of the index matrix (same seed, same interval).
        level: two-sided confidence level (default 0.95: the 2.5th and 97.5th percentiles).
    """
    n = len(base)
    return bootstrap_from_indices(base, variant, resample_indices(n, resamples, seed), level, seed)


def paired_bootstrap(
    base: Mapping[str, float],
    variant: Mapping[str, float],
    resamples: int = DEFAULT_RESAMPLES,
    seed: int | None = 0,
    level: float = DEFAULT_LEVEL,
    what: str = "scores",
) -> PairedBootstrap:
    """Paired bootstrap of per-sequence scores keyed by sequence name (see :func:`paired_bootstrap_arrays`).

    Raises:
        InputContractError: the two mappings hold different sequence names.
    """
    _, b, v = align_scores(base, variant, what)
    return paired_bootstrap_arrays(b, v, resamples, seed, level)
