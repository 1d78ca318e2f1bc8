"""A benchmark: named, sorted sequences with ground truth and attribute flags; :func:`load_benchmark`."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from nighttrack.errors import DataFormatError, MissingDataError, UnknownNameError
from nighttrack.io import read_image_lenient
from nighttrack.registry import resolve
from nighttrack.types import TrackSequence

from . import layouts
from .catalog import BENCHMARKS, kind_of
from .family import FORMATS, FormatEntry, formats_in_order

log = logging.getLogger(__name__)


@dataclass
class Benchmark:
    """A benchmark read from disk; frames are read lazily by each :class:`~nighttrack.types.TrackSequence`.

    Attributes:
        name: the benchmark's name (folder name or JSON stem); results live under ``<results>/<name>/``.
        root: the benchmark folder.
        sequences: sorted by name.
        attribute_names: short attribute names (empty when the benchmark has no attribute flags).
        layout: which on-disk layout was read (a row's ``layout_name`` of
            :data:`~nighttrack.benchmarks.family.FORMATS`).
        kind: the known family (``"UAVDark135"``, ...) or ``None``.
    """

    name: str
    root: Path
    sequences: list[TrackSequence]
    attribute_names: list[str] = field(default_factory=list)
    layout: str = ""
    kind: str | None = None

    def __post_init__(self) -> None:
        self._index = {s.name: s for s in self.sequences}

    def __getitem__(self, key: str | int) -> TrackSequence:
        if isinstance(key, int):
            return self.sequences[key]
        try:
            return self._index[key]
        except KeyError:
            raise UnknownNameError(f"sequence of {self.name}", key, self._index) from None

    def __contains__(self, key: object) -> bool:
        return key in self._index

    def __len__(self) -> int:
        return len(self.sequences)

    def __iter__(self) -> Iterator[TrackSequence]:
        return iter(self.sequences)

    def names(self) -> list[str]:
        """TrackSequence names, sorted."""
        return [s.name for s in self.sequences]

    @property
    def frames(self) -> int:
        """Total number of annotated frames (ground truth rows)."""
        return int(sum(len(s.groundtruth) for s in self.sequences))

    def with_attribute(self, attribute: str) -> list[str]:
        """Names of the sequences whose flag ``attribute`` is set."""
        if attribute not in self.attribute_names:
            raise UnknownNameError(f"attribute of {self.name}", attribute, self.attribute_names)
        return [s.name for s in self.sequences if s.attributes.get(attribute, False)]


def detect_format(path: Path) -> tuple[FormatEntry, Path]:
    """The benchmark format of ``path`` (a row of :data:`~nighttrack.benchmarks.family.FORMATS`) and the
    folder or file its reader takes.

    The rows' detectors are asked in their ``order``; the first that claims the path wins.

    Raises:
        MissingDataError: the path does not exist, or a format's folder is half there (a detector says).
        DataFormatError: no format matches (the message lists what each one looks for).
    """
    if not path.exists():
        raise MissingDataError(f"{path}: benchmark not found")
    rows = formats_in_order()
    for row in rows:
        where = resolve(row.detect)(path)
        if where is not None:
            return row, Path(where)
    if path.is_file():
        formats = ", ".join(FORMATS.names())
        raise DataFormatError(f"{path}: expected a benchmark folder or an index file (formats: {formats})")
    expected = [row.expects.format(name=path.name) for row in rows if row.expects]
    raise DataFormatError(
        f"{path}: unknown benchmark layout; expected {', '.join(expected[:-1])}, or {expected[-1]}"
    )


def detect_layout(path: Path) -> tuple[str, Path]:
    """The layout name of ``path`` (``Benchmark.layout``) and the file or folder its reader takes.

    See :func:`detect_format`; a path to ``data_seq/`` itself is read from its parent.
    """
    row, where = detect_format(path)
    return row.layout_name, where


def _resolve_name(name: str) -> Path | Benchmark | None:
    if name in BENCHMARKS:
        target = BENCHMARKS.get(name)
        return target() if callable(target) else Path(target)
    from nighttrack.weights import nighttrack_home  # $NIGHTTRACK_HOME with its default, as everywhere

    folder = nighttrack_home() / "benchmarks" / name
    return folder if folder.exists() else None


def load_benchmark(path_or_name: str | os.PathLike, skip_bad: bool = False) -> Benchmark:
    """Read a benchmark from a folder, a pysot JSON index, or a registered name.

    Args:
        path_or_name: a path (layout detected, see :func:`detect_layout`) or a name registered in
            :data:`~nighttrack.benchmarks.BENCHMARKS` (e.g. ``"synthdark-mini"``) or a folder under
            ``<nighttrack home>/benchmarks/`` (``$NIGHTTRACK_HOME``, default ``~/.cache/nighttrack``).
        skip_bad: log a warning and skip a sequence that cannot be read (missing or malformed annotation,
            empty folder) instead of raising; a truncated frame is then decoded with a warning naming it
            (:func:`nighttrack.io.read_image` ``lenient``) instead of failing its sequence.

    The format is the first row of :data:`~nighttrack.benchmarks.family.FORMATS` whose detector claims the
    path; a row's ``check`` runs first: a SynthDark folder (``synthdark.json`` beside ``data_seq/``) is
    checked against its manifest (:func:`nighttrack.synthdark.cache.check_synthdark_folder`), so a deleted
    or miscounted file is an error that says how to regenerate it, never a silently smaller benchmark.

    Raises:
        MissingDataError, DataFormatError: one line naming the file (and line) at fault.
        UnknownNameError: neither an existing path nor a registered name.
    """
    path = Path(path_or_name)
    if not path.exists():
        resolved = _resolve_name(str(path_or_name))
        if isinstance(resolved, Benchmark):
            return resolved
        if resolved is None:
            if os.sep in str(path_or_name) or str(path_or_name).startswith("."):
                raise MissingDataError(f"{path}: benchmark not found")
            raise UnknownNameError("benchmark", str(path_or_name), BENCHMARKS.names())
        path = Path(resolved)
    row, where = detect_format(path)
    root, name = (where, where.name) if where.is_dir() else (where.parent, where.stem)
    kind = kind_of(name)
    attribute_names = list(kind.attributes) if kind else []
    if not attribute_names and where.is_dir():
        attribute_names = layouts.declared_attribute_names(root)
    if row.check is not None:
        resolve(row.check)(root)
    sequences = row.resolve()(where, attribute_names, skip_bad)
    if not sequences:
        raise DataFormatError(f"{where}: benchmark has no readable sequences")
    if skip_bad:  # a truncated frame: decoded with a warning naming it, not an error
        for seq in sequences:
            if seq.loader is None:
                seq.loader = read_image_lenient
    if not kind or not where.is_dir():  # the flags the files hold, in first-seen order
        found = (a for s in sequences for a in s.attributes)
        attribute_names = list(dict.fromkeys([*attribute_names, *found]))
    if not any(s.attributes for s in sequences):
        attribute_names = []  # a kind with attributes, but no flag files on disk
    layout = row.layout_name
    log.info("%s: %d sequences (%s layout%s)", name, len(sequences), layout, f", {kind.name}" if kind else "")
    return Benchmark(name, root, sequences, attribute_names, layout, kind.name if kind else None)
