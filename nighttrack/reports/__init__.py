"""Reports and figures of OPE results (the app layer): tables, plots, comparisons, HTML pages.

Public API::

    report(results_root, benchmark, trackers=None, rule="pysot", attributes=False, out=None,
           formats=("table",)) -> Report
    compare(report_or_results, base_tracker, stage_tracker, ...) -> Comparison

The scores come from the benchmarks plug-in (``nighttrack.benchmarks.evaluate_tracker``) and the OPE
metrics of the kernel (``nighttrack.ope``); this package only presents them. ``matplotlib`` is imported
only when a plot is drawn.
"""

from .compare import Comparison, compare
from .report import Report, report

__all__ = ["Comparison", "Report", "compare", "report"]
