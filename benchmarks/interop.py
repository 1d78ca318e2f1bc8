"""Results folders of the reference toolkits, read into our layout (``nighttrack import``).

Layouts found (shared/specs/benchmarks.md §2), ``DIR`` being what the user points at:

* ``pysot`` (pysot-toolkit, STVIR/pysot, SCT, UDAT, CGDenoiser/SNOT): ``<Dataset>/<Tracker>/<seq>.txt``,
  comma-separated floats; ``DIR`` may be the results root, a dataset folder or one tracker folder;
  also the per-sequence form ``<Tracker>/<seq>/<seq>_001.txt`` (pysot's long-term / GOT-10k output).
* ``got10k``: ``<Experiment>/<Tracker>/<seq>.txt`` (comma, ``%.3f``) with ``times/<seq>_time.txt``,
  or ``<Tracker>/<seq>/<seq>_001.txt`` with ``<seq>/<seq>_time.txt`` (the GOT-10k experiment).
* ``pytracking``: ``<tracker>/<param>[_<run id>]/<seq>.txt``, tab-separated integers, with
  ``<seq>_time.txt`` beside; the run is named ``<tracker>_<param>[_<run id>]``.

Boxes are copied as they are (x, y, w, h px; frame-0 convention included: pysot writes GT + 0.5, the
others the GT; the rule set decides what to make of it) and rewritten in our layout
``<results>/<benchmark>/<run>/<seq>.txt`` (comma, full precision) with ``times/<seq>_time.txt`` (seconds
per frame); ``import.json`` beside records the toolkit, the source folder and the renamed sequences.
Sequence names are matched to the benchmark exactly, then ignoring case, then without a dataset prefix
such as pytracking's ``uav_``. Run names follow :func:`nighttrack.paths.check_name`; nothing is read
through a symbolic link out of ``DIR``; all runs are written into temporary folders first and renamed
into place together, so a failed import leaves nothing behind.
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from nighttrack.boxfile import read_box_file, read_number_file
from nighttrack.errors import InputContractError, MissingDataError, UnknownNameError
from nighttrack.io import atomic_write_json, make_temp_dir, replace_dir
from nighttrack.manifest import MANIFEST_NAME
from nighttrack.paths import check_name, temp_prefix
from nighttrack.results import (
    TIME_SUFFIX,
    TIMES_DIR,
    list_result_sequences,
    result_path,
    time_file_for,
    write_run_files,
)

log = logging.getLogger(__name__)

#: Toolkits whose results folders can be read.
TOOLKITS = ("pysot", "got10k", "pytracking")
#: Record written beside the imported results.
IMPORT_RECORD = "import.json"
#: How deep below DIR run folders are looked for.
MAX_DEPTH = 3


@dataclass
class FoundRun:
    """One run (tracker) found in a toolkit's results folder.

    Attributes:
        name: the run's name in our layout.
        folder: where it was found.
        files: sequence name as written by the toolkit -> its results file.
        times: sequence name -> its time file (seconds per frame), where one exists.
    """

    name: str
    folder: Path
    files: dict[str, Path] = field(default_factory=dict)
    times: dict[str, Path] = field(default_factory=dict)


def _flat_files(folder: Path) -> tuple[dict[str, Path], dict[str, Path]]:
    """``<seq>.txt`` files of a folder and their time files (in ``times/``, or beside)."""
    files = {seq: folder / f"{seq}.txt" for seq in list_result_sequences(folder)}
    times = {}
    for seq, path in files.items():
        t = time_file_for(path)
        if t is not None:
            times[seq] = t
    return files, times


def _within(path: Path, source: Path) -> Path:
    """``path`` unless it resolves outside ``source`` (a symbolic link out of the folder): nothing outside
    the folder the user named is read, so no other file's contents can reach a message."""
    root = source.resolve()
    resolved = path.resolve()
    if resolved != root and root not in resolved.parents:
        raise InputContractError(
            f"{path}: a symbolic link to outside {source}; not read (copy the file into the folder instead)"
        )
    return path


def _per_sequence_files(folder: Path) -> tuple[dict[str, Path], dict[str, Path]]:
    """``<seq>/<seq>_001.txt`` (first run of each sequence) and ``<seq>/<seq>_time.txt``."""
    files, times = {}, {}
    for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
        first = sub / f"{sub.name}_001.txt"
        if first.is_file():
            files[sub.name] = first
            t = sub / f"{sub.name}{TIME_SUFFIX}.txt"
            if t.is_file():
                times[sub.name] = t
    return files, times


def run_name(toolkit: str, folder: Path, source: Path) -> str:
    """Our name for a run folder: its name; for pytracking ``<tracker>_<param>`` (parent and folder)."""
    if toolkit == "pytracking" and folder != source:
        return f"{folder.parent.name}_{folder.name}"
    return folder.name


def find_runs(toolkit: str, source: str | os.PathLike) -> list[FoundRun]:
    """Every run folder under ``source`` in ``toolkit``'s layout (see the module docstring).

    Raises:
        UnknownNameError: an unknown toolkit.
        MissingDataError: ``source`` is not a folder, or holds no results files.
    """
    if toolkit not in TOOLKITS:
        raise UnknownNameError("toolkit", toolkit, TOOLKITS)
    source = Path(source)
    if not source.is_dir():
        raise MissingDataError(f"{source}: results folder not found")
    runs: list[FoundRun] = []

    def visit(folder: Path, depth: int) -> None:
        files, times = _flat_files(folder)
        if not files and toolkit in ("pysot", "got10k"):
            files, times = _per_sequence_files(folder)
        if files:
            for path in [*files.values(), *times.values()]:
                _within(path, source)
            runs.append(FoundRun(run_name(toolkit, folder, source), folder, files, times))
            return
        if depth < MAX_DEPTH:
            for sub in sorted(p for p in folder.iterdir() if p.is_dir() and p.name[0] not in "._"):
                if sub.name != TIMES_DIR:
                    visit(_within(sub, source), depth + 1)

    visit(source, 0)
    if not runs:
        raise MissingDataError(f"{source}: no {toolkit} results files (<seq>.txt) found")
    return runs


def match_sequence(name: str, names: Iterable[str]) -> str | None:
    """The benchmark sequence a toolkit's file name stands for: exact, case-insensitive, or without a
    ``<dataset>_`` prefix (pytracking's ``uav_bike1``); ``None`` when none fits."""
    names = list(names)
    if name in names:
        return name
    lower = {n.lower(): n for n in names}
    if name.lower() in lower:
        return lower[name.lower()]
    if "_" in name:
        rest = name.split("_", 1)[1]
        return rest if rest in names else lower.get(rest.lower())
    return None


@dataclass
class ImportSummary:
    """What one run's import did: ``name``, ``folder`` (ours), ``sequences`` written, ``renamed``
    (theirs -> ours), ``unknown`` (files for sequences the benchmark lacks), ``missing`` (benchmark
    sequences without a file), ``timed`` (sequences with times)."""

    name: str
    folder: Path
    sequences: int
    renamed: dict[str, str]
    unknown: list[str]
    missing: list[str]
    timed: int

    def text(self) -> str:
        extra = [f"{len(self.renamed)} renamed"] if self.renamed else []
        extra += [f"{len(self.unknown)} unknown skipped"] if self.unknown else []
        extra += [f"{len(self.missing)} missing"] if self.missing else []
        tail = f" ({', '.join(extra)})" if extra else ""
        return f"{self.name}: {self.sequences} sequences, {self.timed} with times -> {self.folder}{tail}"


def import_results(
    toolkit: str,
    source: str | os.PathLike,
    results_root: str | os.PathLike,
    benchmark,
    name: str | None = None,
    prefix: str = "",
    overwrite: bool = False,
) -> list[ImportSummary]:
    """Read every run under ``source`` (``toolkit`` layout) into ``<results_root>/<benchmark>/<run>/``.

    Every run is written into a temporary folder beside its destination; only when all runs have been
    read are they renamed into place, so a failed import leaves nothing behind (a retry is not blocked).

    Args:
        toolkit: ``pysot``, ``got10k`` or ``pytracking``.
        source: the toolkit's results folder (root, dataset folder or one run); symbolic links out of it
            are refused.
        results_root: our results root.
        benchmark: a :class:`~nighttrack.benchmarks.Benchmark`: the destination name and the sequences
            the files are matched to.
        name: the run's name in our layout (only when ``source`` holds one run).
        prefix: prepended to every run name (e.g. ``pub-``), so published runs never mix with ours.
        overwrite: replace a run folder that already holds results (only one holding nothing but results,
            time files and the run's records).

    Raises:
        InputContractError: ``name`` with several runs; a run name that is not one file name
            (:func:`nighttrack.paths.check_name`); a destination that holds results already; a symbolic
            link out of ``source``.
        DataFormatError: a malformed file (file and line named).
    """
    runs = find_runs(toolkit, source)
    if name is not None and len(runs) > 1:
        raise InputContractError(f"import: --name given but {source} holds {len(runs)} runs")
    seqs = {s.name: s for s in benchmark.sequences}
    planned: list[tuple[FoundRun, str, Path]] = []
    for run in runs:
        ours = check_name(prefix + (name or run.name), "run name (--prefix and --name, or the folder's)")
        dest = result_path(results_root, benchmark.name, ours, "x").parent
        if any(ours == other for _, other, _ in planned):
            raise InputContractError(f"{run.folder}: a second run named '{ours}' (use --prefix or --name)")
        if dest.is_dir() and any(dest.glob("*.txt")) and not overwrite:
            raise InputContractError(f"{dest}: holds results already (use --overwrite or --name/--prefix)")
        if dest.exists():
            _check_run_folder(dest)
        planned.append((run, ours, dest))
    staged: list[tuple[Path, Path]] = []
    summaries = []
    try:
        for run, ours, dest in planned:
            tmp = make_temp_dir(dest.parent, prefix=temp_prefix(ours))
            staged.append((tmp, dest))
            summaries.append(_import_run(toolkit, run, ours, tmp, dest, benchmark.name, seqs))
        for tmp, dest in staged:
            replace_dir(tmp, dest)
    finally:
        for tmp, _ in staged:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return summaries


#: What a run folder of ours may hold besides ``<seq>.txt`` files: ``--overwrite`` replaces nothing else.
RUN_RECORDS = (TIMES_DIR, IMPORT_RECORD, MANIFEST_NAME)


def _check_run_folder(dest: Path) -> None:
    """Refuse to replace ``dest`` when it holds anything the project does not write in a run folder."""
    for entry in sorted(dest.iterdir()):
        if entry.name in RUN_RECORDS or (entry.suffix == ".txt" and entry.is_file()):
            continue
        raise InputContractError(
            f"{dest}: holds {entry.name!r}, which is not a results file; move it or use --name/--prefix"
        )


def _import_run(
    toolkit: str, run: FoundRun, ours: str, tmp: Path, dest: Path, benchmark_name: str, seqs: dict
) -> ImportSummary:
    """Write one run's files into ``tmp/<seq>.txt`` (and ``times/``) and its ``import.json``."""
    renamed, unknown, written, timed = {}, [], [], 0
    for theirs, path in run.files.items():
        seq = match_sequence(theirs, seqs)
        if seq is None:
            unknown.append(theirs)
            continue
        if seq != theirs:
            renamed[theirs] = seq
        boxes = read_box_file(path, what="results")
        times = read_number_file(run.times[theirs], what="times") if theirs in run.times else None
        if times is not None and len(times) != len(boxes):
            log.warning("%s: %d times for %d boxes; times dropped", run.times[theirs], len(times), len(boxes))
            times = None
        if len(boxes) != len(seqs[seq].groundtruth):
            log.warning("%s: %d lines for %d ground-truth rows", path, len(boxes), len(seqs[seq].groundtruth))
        write_run_files(tmp, seq, boxes, times)
        written.append(seq)
        timed += times is not None
    if unknown:
        shown = ", ".join(unknown[:5]) + (" ..." if len(unknown) > 5 else "")
        log.warning("%s: %d files for sequences not in %s skipped: %s", run.folder, len(unknown),
                    benchmark_name, shown)  # fmt: skip
    if not written:
        raise MissingDataError(f"{run.folder}: no results file matches a sequence of {benchmark_name}")
    missing = [s for s in seqs if s not in set(written)]
    record = {"toolkit": toolkit, "source": str(Path(run.folder).resolve()), "sequences": len(written),
              "renamed": renamed, "unknown": unknown, "missing": missing}  # fmt: skip
    atomic_write_json(tmp / IMPORT_RECORD, record)
    return ImportSummary(ours, dest, len(written), renamed, unknown, missing, timed)
