"""Paired bootstrap over sequences: interval, determinism, loop reference, coverage."""

from __future__ import annotations

import numpy as np
import pytest

from nighttrack.bootstrap import (
    align_scores,
    bootstrap_from_indices,
    paired_bootstrap,
    paired_bootstrap_arrays,
    record_cell_text,
    record_interval_text,
    resample_indices,
)
from nighttrack.errors import InputContractError


def _loop_reference(base, variant, indices, level=0.95):
    """One resample at a time, plain Python: Δ% and difference per resample, then the percentiles."""
    rel, diff = [], []
    for row in indices:
        b = sum(base[i] for i in row) / len(row)
        v = sum(variant[i] for i in row) / len(row)
        diff.append(v - b)
        if b != 0:
            rel.append((v - b) / b * 100.0)
    a = (1 - level) / 2 * 100
    return (
        np.percentile(rel, [a, 100 - a]),
        np.percentile(diff, [a, 100 - a]),
        sum(d > 0 for d in diff) / len(diff),
    )


def test_constant_shift_gives_an_interval_that_excludes_zero_and_holds_the_truth():
    rng = np.random.default_rng(1)
    base = rng.uniform(0.3, 0.6, 40)
    variant = base + 0.04
    r = paired_bootstrap_arrays(base, variant, resamples=2000, seed=0)
    true = 0.04 / base.mean() * 100
    assert r.estimate == pytest.approx(true)
    assert r.diff == pytest.approx(0.04)
    assert 0 < r.low <= true <= r.high
    assert r.diff_low == pytest.approx(0.04) and r.diff_high == pytest.approx(0.04)
    assert r.p_positive == 1.0 and r.n == 40 and r.resamples == 2000


def test_identical_arrays_give_zero_interval():
    base = np.linspace(0.1, 0.9, 17)
    r = paired_bootstrap_arrays(base, base.copy(), resamples=500, seed=3)
    assert (r.estimate, r.low, r.high, r.diff, r.diff_low, r.diff_high) == (0, 0, 0, 0, 0, 0)
    assert r.p_positive == 0.0
    assert r.interval_text() == "[+0.0, +0.0]"


def test_seeded_determinism():
    rng = np.random.default_rng(2)
    base, variant = rng.uniform(0, 1, 25), rng.uniform(0, 1, 25)
    a = paired_bootstrap_arrays(base, variant, resamples=1000, seed=7)
    b = paired_bootstrap_arrays(base, variant, resamples=1000, seed=7)
    c = paired_bootstrap_arrays(base, variant, resamples=1000, seed=8)
    assert a == b and a != c
    assert np.array_equal(resample_indices(25, 10, 7), resample_indices(25, 10, 7))


def test_vectorised_equals_loop_reference():
    rng = np.random.default_rng(4)
    base, variant = rng.uniform(0.2, 0.8, 9), rng.uniform(0.2, 0.8, 9)
    idx = resample_indices(9, 300, seed=5)
    r = bootstrap_from_indices(base, variant, idx)
    (lo, hi), (dlo, dhi), p = _loop_reference(base.tolist(), variant.tolist(), idx)
    assert (r.low, r.high) == pytest.approx((lo, hi), rel=1e-12)
    assert (r.diff_low, r.diff_high) == pytest.approx((dlo, dhi), abs=1e-12)
    assert r.p_positive == pytest.approx(p)


def test_coverage_of_the_95_interval():
    """200 simulated datasets with a known mean difference: the interval holds the truth ~95 % of the time."""
    rng = np.random.default_rng(11)
    n, true_diff, hits_abs, hits_rel = 30, 0.03, 0, 0
    base_mean = 0.5
    true_rel = true_diff / base_mean * 100
    for k in range(200):
        base = rng.normal(base_mean, 0.15, n)
        variant = base + true_diff + rng.normal(0, 0.05, n)
        r = paired_bootstrap_arrays(base, variant, resamples=1000, seed=k)
        hits_abs += r.diff_low <= true_diff <= r.diff_high
        hits_rel += r.low <= true_rel <= r.high
    assert 0.88 * 200 <= hits_abs <= 0.99 * 200
    assert 0.85 * 200 <= hits_rel <= 0.99 * 200


def test_named_scores_are_aligned_and_mismatches_refused():
    base = {"b": 0.4, "a": 0.2, "c": 0.6}
    variant = {"c": 0.7, "a": 0.3, "b": 0.5}
    names, b, v = align_scores(base, variant)
    assert names == ["a", "b", "c"] and b.tolist() == [0.2, 0.4, 0.6] and v.tolist() == [0.3, 0.5, 0.7]
    r = paired_bootstrap(base, variant, resamples=200, seed=0)
    assert r.diff == pytest.approx(0.1) and r.estimate == pytest.approx(25.0)
    with pytest.raises(InputContractError, match="sequence sets differ.*only in the base: b.*variant: d"):
        paired_bootstrap(base, {"a": 0.1, "c": 0.2, "d": 0.3}, what="AUC")


def test_zero_resamples_and_zero_base():
    r = paired_bootstrap_arrays([0.2, 0.4], [0.3, 0.5], resamples=0)
    assert r.resamples == 0 and np.isnan(r.low) and r.interval_text() == "[-]"
    assert r.to_dict()["low"] is None and r.to_dict()["estimate"] == pytest.approx(100 / 3)
    z = paired_bootstrap_arrays([0.0, 0.0], [0.1, 0.2], resamples=100)
    assert np.isnan(z.estimate) and np.isnan(z.low) and z.diff_low > 0


def test_record_interval_text_of_a_record():
    record = paired_bootstrap({"a": 0.5, "b": 0.4, "c": 0.3}, {"a": 0.6, "b": 0.4, "c": 0.35}, 200, 1)
    assert record_interval_text(record.to_dict()) == record.interval_text()
    assert record_interval_text(None) == "" and record_interval_text({"low": None, "high": 2.0}) == ""
    assert record_interval_text({"low": -1.25, "high": 3.0}, decimals=2) == "[-1.25, +3.00]"


def test_record_cell_text_is_the_estimate_and_its_interval():
    assert record_cell_text({"estimate": 8.771, "low": 3.12, "high": 14.2}) == "+8.77 [+3.1, +14.2]"
    assert record_cell_text({"estimate": 8.771, "low": None, "high": 14.2}, decimals=1) == "+8.8"
    assert record_cell_text(None) == "-" and record_cell_text({"estimate": None}) == "-"
