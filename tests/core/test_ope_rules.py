"""OPE metrics: hand-computed cases for every rule set, edge cases, and the vectorised scorer against
the frame-by-frame reference on random data with NaN, zero and border rows."""

from __future__ import annotations

import numpy as np
import pytest
from nighttrack.benchmarks import (
    NORM_PRECISION_THRESHOLDS,
    SUCCESS_THRESHOLDS,
    get_rule,
    iou_xywh,
    list_rules,
    score_sequence,
    score_sequences,
)

from nighttrack.errors import InputContractError, UnknownNameError
from nighttrack.ope import rule_violation
from nighttrack.ope_reference import reference_curves

NAN = [np.nan] * 4
#: 8 frames: frame 0 = GT + 0.5 (pysot trackers), an exact frame, a GT touching the left border (x = 0),
#: a NaN GT row, an all-zero GT row, a 1/3-overlap frame, a zero-size prediction, a lost frame.
GT = np.array(
    [[10, 10, 10, 10], [20, 20, 10, 20], [0, 30, 10, 10], NAN, [0, 0, 0, 0], [50, 50, 20, 20],
     [50, 50, 20, 20], [50, 50, 20, 20]], dtype=float,
)  # fmt: skip
PRED = np.array(
    [[10.5, 10.5, 10, 10], [20, 20, 10, 20], [5, 30, 10, 10], [30, 30, 10, 10], [40, 40, 10, 10],
     [60, 50, 20, 20], [50, 50, 0, 0], [80, 80, 20, 20]], dtype=float,
)  # fmt: skip
# Success hits per frame (thresholds i*0.05, IoU > t): frame 0 IoU 90.25/109.75 = 0.822 -> 17, IoU 1 -> 20,
# IoU 1/3 -> 7. Precision at 20 px: invalid GT -> hit; NaN -> miss; zero GT -> CLE 63.6 (got10k) -> miss.
HAND = {
    #  rule            success hits per frame              frames  P@20 hits
    "pysot":         ([17, 20, 7, 0, 0, 7, 0, 0],          8,      7),
    "pysot-toolkit": ([17, 20, 0, 0, 0, 7, 0, 0],          8,      7),  # x = 0 fails "all four > 0"
    "got10k-otb":    ([20, 20, 7, 0, 0, 7, 0, 0],          8,      5),  # frame 0 = GT; NaN/zero GT miss
    "got10k-uav":    ([20, 20, 7, 0, 7, 0, 0],             7,      5),  # NaN row dropped
    "otb-matlab":    ([20, 20, 0, 0, 0, 7, 7, 0],          8,      7),  # zero-size prediction carried over
    "pytracking-uav": ([20, 20, 7, 0, 0, 7, 7, 0],         8,      7),  # w, h > 0 mask; zero size carried
}  # fmt: skip
#: ``pytracking`` refuses the NaN GT row; without it (frame 3 dropped) invalid rows are precision misses.
HAND_PYTRACKING = ([20, 20, 7, 0, 7, 7, 0], 7, 5)


@pytest.mark.parametrize("rule", list(HAND))
def test_hand_computed_example(rule):
    hits, frames, p20 = HAND[rule]
    c = score_sequence(GT, PRED, rule)
    assert c.frames.tolist() == [frames]
    assert c.success[0].mean() == pytest.approx(sum(hits) / (21 * frames), abs=1e-12)
    assert c.precision[0, 20] == pytest.approx(p20 / frames, abs=1e-12)


def test_pytracking_rule_refuses_nan_gt_and_scores_invalid_rows_as_misses():
    with pytest.raises(InputContractError, match="NaN ground truth at row 4"):
        score_sequence(GT, PRED, "pytracking")
    keep = [0, 1, 2, 4, 5, 6, 7]
    c = score_sequence(GT[keep], PRED[keep], "pytracking")
    hits, frames, p20 = HAND_PYTRACKING
    assert c.success[0].mean() == pytest.approx(sum(hits) / (21 * frames))
    assert c.precision[0, 20] == pytest.approx(p20 / frames)
    bad = PRED[keep].copy()
    bad[3, 2] = -1.0
    with pytest.raises(InputContractError, match="negative-size prediction at line 4"):
        score_sequence(GT[keep], bad, "pytracking-uav")
    bad[3] = np.nan
    with pytest.raises(InputContractError, match="NaN or negative-size prediction at line 4"):
        score_sequence(GT[keep], bad, "pytracking")
    ok = PRED[keep].copy()
    ok[0] = np.nan  # frame 0 is replaced by the ground truth: not checked
    assert rule_violation(GT[keep], ok, "pytracking") is None


def test_hand_computed_values_written_out():
    assert score_sequence(GT, PRED, "pysot").success.mean() == pytest.approx(0.303571, abs=5e-7)
    assert score_sequence(GT, PRED, "got10k-uav").success.mean() == pytest.approx(0.367347, abs=5e-7)
    assert score_sequence(GT, PRED, "got10k-uav").precision[0, 20] == pytest.approx(0.714286, abs=5e-7)
    # pysot normalised precision at 0.20: frames 0, 1 hit; NaN and zero GT are invalid -> hits; others miss
    assert score_sequence(GT, PRED, "pysot").norm_precision[0, 20] == pytest.approx(4 / 8)


def test_frame0_shift_iou_formula():
    w = h = 10.0
    expected = (w - 0.5) * (h - 0.5) / (2 * w * h - (w - 0.5) * (h - 0.5))
    iou = iou_xywh(np.array([[10.0, 10, w, h]]), np.array([[10.5, 10.5, w, h]]))
    assert iou[0] == pytest.approx(expected) and expected == pytest.approx(0.8223, abs=1e-4)


def test_success_is_strict_and_precision_inclusive():
    gt = np.array([[0.0, 0, 10, 10], [100, 100, 10, 10]])
    pred = np.array([[0.0, 0, 10, 5], [112, 116, 10, 10]])  # IoU exactly 0.5; CLE exactly 20
    c = score_sequence(gt, pred, "pysot")
    assert c.success[0, 10] == 0.0 and c.success[0, 9] == 0.5  # IoU 0.5 is not > 0.5
    assert c.precision[0, 20] == 1.0 and c.precision[0, 19] == 0.5  # CLE 20 is <= 20
    assert c.success[0, 20] == 0.0  # S(1.0) = 0 always, even for a perfect frame
    perfect = score_sequence(gt, gt, "pysot")
    assert perfect.success[0, 20] == 0.0 and perfect.success[0, 19] == 1.0
    assert perfect.success[0].mean() == pytest.approx(20 / 21)


def test_thresholds_bit_identical_to_pysot():
    np.testing.assert_array_equal(SUCCESS_THRESHOLDS, np.arange(0, 1.05, 0.05))
    assert SUCCESS_THRESHOLDS[3] == 0.15000000000000002


def test_border_box_differs_between_pysot_rules():
    gt = np.array([[0.0, 5, 10, 10], [5, 0, 10, 10]])  # touching the left / top border
    pysot = score_sequence(gt, gt, "pysot").success[0].mean()
    toolkit = score_sequence(gt, gt, "pysot-toolkit").success[0].mean()
    assert pysot == pytest.approx(20 / 21) and toolkit == 0.0
    assert score_sequence(gt, gt + 30, "pysot-toolkit").precision[0, 20] == 0.0  # centre valid: scored


def test_nan_prediction_is_a_miss_everywhere():
    gt = np.array([[10.0, 10, 10, 10], [10, 10, 10, 10]])
    pred = np.array([[10.0, 10, 10, 10], NAN])
    for rule in ("pysot", "pysot-toolkit", "got10k-otb", "got10k-uav"):
        c = score_sequence(gt, pred, rule)
        assert c.success[0, 0] == 0.5 and c.precision[0, 50] == 0.5, rule
    # the MATLAB toolkit carries the previous box over an all-NaN prediction
    assert score_sequence(gt, pred, "otb-matlab").success[0, 0] == 1.0


def test_matlab_repair_chains_and_partial_nan():
    gt = np.array([[10.0, 10, 10, 10]] * 4)
    pred = np.array([[10.0, 10, 10, 10], [10, 10, -1, 5], NAN, [np.nan, 10, 10, 10]])
    c = score_sequence(gt, pred, "otb-matlab")
    # frames 1 and 2 take frame 0's box (chained); frame 3 has only one NaN field: MATLAB does not repair
    assert c.success[0, 0] == 0.75


def test_all_nan_sequence_under_got10k_uav_scores_zero():
    gt = np.array([NAN, NAN])
    c = score_sequence(gt, np.ones((2, 4)), "got10k-uav")
    assert c.frames.tolist() == [0] and c.success.sum() == 0 and c.precision.sum() == 0


def test_sequences_weigh_equally_not_frames():
    gt1, gt2 = np.array([[0.0, 0, 10, 10]] * 2), np.array([[0.0, 0, 10, 10]] * 6)
    c = score_sequences([gt1, gt2], [gt1, gt2 + 100], "got10k-otb")
    # frame 0 is replaced by GT: sequence 2 hits 1 of 6 frames
    assert c.success[:, 0].tolist() == [1.0, pytest.approx(1 / 6)]
    assert c.success[:, 0].mean() == pytest.approx((1 + 1 / 6) / 2)  # not 3/8 (frame-pooled)


def test_length_check_and_unknown_rule():
    with pytest.raises(ValueError, match="3 rows for 2"):
        score_sequences([np.zeros((2, 4))], [np.zeros((3, 4))])
    with pytest.raises(UnknownNameError, match="did you mean 'pysot'"):
        get_rule("pysott")
    assert list_rules()[0] == "pysot" and set(list_rules()) == set(HAND) | {"pytracking"}


def _random_case(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    gt = np.hstack([rng.uniform(-5, 60, (n, 2)), rng.uniform(1, 30, (n, 2))])
    kind = rng.integers(0, 10, n)
    gt[kind == 0] = np.nan
    gt[kind == 1] = 0.0
    gt[kind == 2, 0] = 0.0  # left border
    gt[kind == 3, 1] = rng.uniform(-3, 0, (kind == 3).sum())
    pred = gt + rng.normal(0, 4, (n, 4))
    pred[np.isnan(pred)] = 20.0
    pk = rng.integers(0, 12, n)
    pred[pk == 0] = np.nan
    pred[pk == 1, 2] = 0.0
    pred[pk == 2, 3] = -2.0
    pred[pk == 3, 0] = np.nan  # partial NaN
    pred[pk == 4] = rng.uniform(0, 80, ((pk == 4).sum(), 4))
    pred[0] = gt[0] + [0.5, 0.5, 0, 0]
    return gt, pred


@pytest.mark.parametrize("rule", [*HAND, "pytracking"])
def test_vectorised_matches_frame_by_frame_reference(rule):
    rng = np.random.default_rng(7)
    gts, preds = zip(*(_random_case(rng, int(n)) for n in rng.integers(1, 60, 12)))
    if rule.startswith("pytracking"):  # inputs it accepts: no NaN GT (pytracking), no NaN/negative boxes
        gts = [np.where(np.isnan(g), 3.0, g) for g in gts] if rule == "pytracking" else gts
        preds = [np.where(np.isnan(p), 7.0, np.abs(p)) for p in preds]
    curves = score_sequences(list(gts), list(preds), rule)
    for i, (g, p) in enumerate(zip(gts, preds)):
        ref = reference_curves(g, p, rule)
        np.testing.assert_array_equal(curves.success[i], ref["success"])
        np.testing.assert_array_equal(curves.precision[i], ref["precision"])
        np.testing.assert_array_equal(curves.norm_precision[i], ref["norm_precision"])


def test_got10k_rules_match_the_got10k_package():
    """Golden curves from PyPI got10k 0.1.3 itself (tests/data/benchmarks/got10k_oracle.json, made by
    tests/benchmarks/got10k_oracle.py): our got10k-otb and got10k-uav rules reproduce them bit for bit."""
    import json

    from tests.conftest import REPO

    data = json.loads((REPO / "tests" / "data" / "benchmarks" / "got10k_oracle.json").read_text())
    assert set(data["curves"]) == {"got10k-otb", "got10k-uav"} and len(data["cases"]) == 7
    for rule, per_case in data["curves"].items():
        for name, curves in per_case.items():
            case = data["cases"][name]
            c = score_sequence(np.array(case["gt"]), np.array(case["pred"]), rule)
            np.testing.assert_array_equal(c.success[0], curves["success"], err_msg=f"{rule} {name}")
            np.testing.assert_array_equal(c.precision[0], curves["precision"], err_msg=f"{rule} {name}")
    hand = data["curves"]["got10k-otb"]["hand"]
    assert np.mean(hand["success"]) == pytest.approx(54 / 168) and hand["precision"][20] == 5 / 8


#: One realisation of the spec's §3.4 worked example (its boxes are not published; these have the same
#: structure: frame 0 = GT + 0.5, a GT with x = 0, a NaN GT row, an all-zero GT row, 8 frames).
SPEC_GT = np.array(
    [[100, 100, 20, 20], [0, 50, 20, 20], NAN, [0, 0, 0, 0], [200, 200, 30, 30], [200, 200, 20, 20],
     [300, 300, 20, 20], [300, 300, 20, 20]], dtype=float,
)  # fmt: skip
SPEC_PRED = np.array(
    [[100.5, 100.5, 20, 20], [2, 50, 20, 20], [10, 10, 5, 5], [50, 50, 20, 20], [200, 200, 30, 30],
     [202, 200, 20, 20], [400, 400, 20, 20], [400, 400, 20, 20]], dtype=float,
)  # fmt: skip


@pytest.mark.parametrize(
    "rule, auc, p20",
    [
        ("got10k-otb", 0.440476, 0.500000),
        ("got10k-uav", 0.503401, 0.571429),
        ("pysot-toolkit", 0.333333, 0.750000),
        ("pysot", 0.434524, 0.750000),
        ("otb-matlab", 57 / 168, 0.750000),  # not in the spec's table: frame 0 = GT, x = 0 row invalid
    ],
)
def test_spec_worked_example_numbers(rule, auc, p20):
    c = score_sequence(SPEC_GT, SPEC_PRED, rule)
    assert c.success[0].mean() == pytest.approx(auc, abs=5e-7)
    assert c.precision[0, 20] == pytest.approx(p20, abs=5e-7)


@pytest.mark.parametrize(
    "thresholds, scale", [(SUCCESS_THRESHOLDS, 20.0), (NORM_PRECISION_THRESHOLDS, 100.0)], ids=["iou", "norm"]
)
def test_threshold_index_is_exact_at_ties(thresholds, scale):
    from nighttrack.ope import _threshold_index

    t = np.asarray(thresholds)
    x = np.concatenate([t, np.nextafter(t, -np.inf), np.nextafter(t, np.inf), [-1.0, 7.0, np.inf, 0.0]])
    x = np.concatenate([x, np.random.default_rng(0).uniform(-0.1, 1.2, 1000)])
    np.testing.assert_array_equal(_threshold_index(x, t, scale), np.searchsorted(t, x, side="left"))
