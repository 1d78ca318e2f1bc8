"""Regenerate tests/data/benchmarks/got10k_oracle.json: got10k's own curves for fixed test cases.

Two steps, two environments (got10k is not a dependency of nighttrack; spec §7):

    .venv/bin/python tests/benchmarks/got10k_oracle.py cases /tmp/cases.json
    python3 -m venv /tmp/oracle && /tmp/oracle/bin/pip install got10k==0.1.3 numpy six shapely matplotlib
    /tmp/oracle/bin/python tests/benchmarks/got10k_oracle.py oracle /tmp/cases.json \
        tests/data/benchmarks/got10k_oracle.json

The oracle step sets frame 0 of each prediction to the GT, then calls ``_calc_metrics`` and
``_calc_curves`` of ``ExperimentOTB`` and ``ExperimentUAV123`` (built with ``object.__new__``, so no
dataset is touched, with ``nbins_iou = 21`` and ``nbins_ce = 51``).
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

SOURCE = (
    "Curves computed by the PyPI got10k 0.1.3 package (ExperimentOTB / ExperimentUAV123 _calc_metrics + "
    "_calc_curves, nbins_iou=21, nbins_ce=51, frame 0 of the prediction set to the GT), as in "
    "shared/specs/benchmarks.md section 7, on the cases below (the 8-frame hand example of "
    "tests/core/test_ope_rules.py and 6 random cases of its _random_case with seed 11). "
    "Regenerate with tests/benchmarks/got10k_oracle.py."
)


def make_cases(out: Path) -> None:
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from tests.core.test_ope_rules import GT, PRED, _random_case

    rng = np.random.default_rng(11)
    cases = {"hand": (GT, PRED)}
    for i in range(6):
        cases[f"random{i}"] = _random_case(rng, int(rng.integers(5, 40)))
    out.write_text(json.dumps({k: {"gt": g.tolist(), "pred": p.tolist()} for k, (g, p) in cases.items()}))


def run_oracle(cases_path: Path, out: Path) -> None:
    import numpy as np
    from got10k.experiments.otb import ExperimentOTB
    from got10k.experiments.uav123 import ExperimentUAV123

    warnings.simplefilter("ignore")
    cases = json.loads(cases_path.read_text())
    curves: dict = {}
    for cls, rule in ((ExperimentOTB, "got10k-otb"), (ExperimentUAV123, "got10k-uav")):
        exp = object.__new__(cls)
        exp.nbins_iou, exp.nbins_ce = 21, 51
        for name, case in cases.items():
            gt = np.array(case["gt"], dtype=float)
            pred = np.array(case["pred"], dtype=float)
            pred[0] = gt[0]
            ious, errors = exp._calc_metrics(pred, gt)
            success, precision = exp._calc_curves(ious, errors)
            curves.setdefault(rule, {})[name] = {
                "success": np.asarray(success).tolist(),
                "precision": np.asarray(precision).tolist(),
            }
    out.write_text(json.dumps({"_source": SOURCE, "cases": cases, "curves": curves}))


if __name__ == "__main__":
    if sys.argv[1:2] == ["cases"] and len(sys.argv) == 3:
        make_cases(Path(sys.argv[2]))
    elif sys.argv[1:2] == ["oracle"] and len(sys.argv) == 4:
        run_oracle(Path(sys.argv[2]), Path(sys.argv[3]))
    else:
        raise SystemExit(__doc__)
