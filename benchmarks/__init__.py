"""The benchmarks plug-in: benchmark formats and their readers, OPE evaluation of results, the audit.

Public API (other parts call these names only)::

    load_benchmark(path_or_name, skip_bad=False) -> Benchmark
    read_results(path) -> np.ndarray (N x 4)
    write_results(results_root, benchmark_name, tracker_name, sequence_name, boxes, times=None) -> Path
    result_path(results_root, benchmark_name, tracker_name, sequence_name) -> Path
    evaluate_tracker(benchmark, results_root, tracker_name, rule="pysot", pad=False, skip_bad=False)
        -> TrackerEval
    audit_benchmark(benchmark) -> AuditReport
    FORMATS: the benchmark-format family table (``family.py``): one row per on-disk format.
    BENCHMARKS: named benchmarks (e.g. ``synthdark-mini``), lazily resolved to a folder.

Boxes are (x, y, w, h) floats in pixels, 0-based. The OPE metrics, rule sets, bootstrap and results
files are the kernel's (``nighttrack.ope``, ``nighttrack.rules``, ``nighttrack.bootstrap``,
``nighttrack.results``; re-exported here); reports, comparisons and figures are the app's
(``nighttrack.reports``); the SynthDark generator is its own plug-in (``nighttrack.synthdark``).
"""

from nighttrack.boxfile import parse_boxes, read_box_file
from nighttrack.ope import (
    NORM_PRECISION_THRESHOLDS,
    PRECISION_THRESHOLDS,
    SUCCESS_THRESHOLDS,
    Curves,
    centre_error,
    iou_xywh,
    score_sequence,
    score_sequences,
)
from nighttrack.results import list_trackers, read_results, read_times, result_path, time_path, write_results
from nighttrack.rules import DEFAULT_RULE, Rule, get_rule, list_rules

from .audit import AuditReport, audit_benchmark
from .benchmark import Benchmark, detect_format, detect_layout, load_benchmark
from .catalog import BENCHMARKS, kind_of, known_kinds
from .evaluation import TrackerEval, evaluate_tracker, match_length, pool_evals
from .family import FORMATS, FormatEntry

__all__ = [
    "BENCHMARKS",
    "DEFAULT_RULE",
    "FORMATS",
    "NORM_PRECISION_THRESHOLDS",
    "PRECISION_THRESHOLDS",
    "SUCCESS_THRESHOLDS",
    "AuditReport",
    "Benchmark",
    "Curves",
    "FormatEntry",
    "Rule",
    "TrackerEval",
    "audit_benchmark",
    "centre_error",
    "detect_format",
    "detect_layout",
    "evaluate_tracker",
    "get_rule",
    "iou_xywh",
    "kind_of",
    "known_kinds",
    "list_rules",
    "list_trackers",
    "load_benchmark",
    "match_length",
    "parse_boxes",
    "pool_evals",
    "read_box_file",
    "read_results",
    "read_times",
    "result_path",
    "score_sequence",
    "score_sequences",
    "time_path",
    "write_results",
]
