"""A benchmark: named, sorted sequences with ground truth and attribute flags; :func:`load_benchmark`."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from nighttrack.errors import DataFormatError, MissingDataError, UnknownNameError
from nighttrack.types import TrackSequence

from . import layouts
from .catalog import BENCHMARKS, kind_of

log = logging.getLogger(__name__)

#: Layout names, in the order detection tries them.
LAYOUTS = ("data_seq", "sequences", "pysot_json", "per_sequence")


@dataclass
class Benchmark:
    """A benchmark read from disk; frames are read lazily by each :class:`~nighttrack.types.TrackSequence`.

    Attributes:
        name: the benchmark's name (folder name or JSON stem); results live under ``<results>/<name>/``.
        root: the benchmark folder.
        sequences: sorted by name.
        attribute_names: short attribute names (empty when the benchmark has no attribute flags).
        layout: which on-disk layout was read (one of :data:`LAYOUTS`).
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


def detect_layout(path: Path) -> tuple[str, Path]:
    """The layout of ``path`` and the file or folder its reader takes.

    A ``.json`` file is a pysot index; a folder holding ``data_seq/`` + ``anno/`` is ``data_seq``;
    ``Sequences/`` is ``sequences``; ``<folder name>.json`` is ``pysot_json``; sequence folders with
    ``imgs/`` or ``groundtruth_rect.txt`` are ``per_sequence``. A path to ``data_seq/`` itself is read
    from its parent.

    Raises:
        MissingDataError: the path does not exist.
        DataFormatError: no layout matches (the message lists what was looked for).
    """
    if not path.exists():
        raise MissingDataError(f"{path}: benchmark not found")
    if path.is_file():
        if path.suffix.lower() == ".json":
            return "pysot_json", path
        raise DataFormatError(f"{path}: expected a benchmark folder or a pysot .json index")
    if path.name in ("data_seq", "Sequences") and path.parent.is_dir():
        path = path.parent
    if (path / "data_seq").is_dir():
        if not (path / "anno").is_dir():
            raise MissingDataError(f"{path / 'anno'}: annotation folder not found (data_seq/ has no anno/)")
        return "data_seq", path
    if (path / "Sequences").is_dir():
        return "sequences", path
    index = path / f"{path.name}.json"
    if index.is_file():
        return "pysot_json", index
    if any(layouts.is_per_sequence_dir(p) for p in path.iterdir() if p.is_dir()):
        return "per_sequence", path
    raise DataFormatError(
        f"{path}: unknown benchmark layout; expected data_seq/+anno/, Sequences/+anno_revise/, "
        f"{path.name}.json, or <seq>/imgs/+<seq>/groundtruth_rect.txt"
    )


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
            empty folder) instead of raising.

    A SynthDark folder (``synthdark.json`` beside ``data_seq/``) is first checked against its manifest
    (:func:`~nighttrack.benchmarks.synthdark.cache.check_synthdark_folder`): a deleted or miscounted file
    is an error that says how to regenerate it, never a silently smaller benchmark.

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
    layout, where = detect_layout(path)
    root = where.parent if layout == "pysot_json" else where
    name = where.stem if layout == "pysot_json" else where.name
    kind = kind_of(name)
    attribute_names = list(kind.attributes) if kind else []
    if not attribute_names and layout != "pysot_json":
        attribute_names = layouts.declared_attribute_names(root)
    if layout == "pysot_json":
        sequences, attribute_names = layouts.read_pysot_json(where, attribute_names, skip_bad)
    elif layout == "data_seq":
        if (root / "synthdark.json").is_file():  # a generated SynthDark folder: check it against its manifest
            from nighttrack.registry import resolve

            resolve("nighttrack.synthdark.cache:check_synthdark_folder")(root)
        sequences = layouts.read_data_seq(root, attribute_names, skip_bad)
    elif layout == "sequences":
        sequences = layouts.read_sequences_layout(root, attribute_names, skip_bad)
    else:
        sequences = layouts.read_per_sequence(root, attribute_names, skip_bad)
    if not sequences:
        raise DataFormatError(f"{where}: benchmark has no readable sequences")
    if not kind and not attribute_names:
        attribute_names = list(dict.fromkeys(a for s in sequences for a in s.attributes))
    if not any(s.attributes for s in sequences):
        attribute_names = []  # a kind with attributes, but no flag files on disk
    log.info("%s: %d sequences (%s layout%s)", name, len(sequences), layout, f", {kind.name}" if kind else "")
    return Benchmark(name, root, sequences, attribute_names, layout, kind.name if kind else None)
