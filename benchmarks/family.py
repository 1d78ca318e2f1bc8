"""The benchmark-format family table: one row per on-disk format, holding its reader and detector as data.

Each row (:class:`FormatEntry`) names its reader (the row's ``target``), its detector, the layout name
a loaded :class:`~nighttrack.benchmarks.Benchmark` records, the published benchmarks that ship in it,
and what its detector looks for (for the error listing every format). :func:`~nighttrack.benchmarks.
load_benchmark` asks the detectors in ``order`` and reads the folder with the first row that claims it;
there is no other dispatch. Readers and detectors are lazy (``"module:attr"`` strings), as in the other
family tables.

A new format is one row here and its reader file (see ``docs/extending.md``, "Add a benchmark format");
``tests/core/test_family_tables.py`` checks every row on a folder written in its format.
"""

from __future__ import annotations

from dataclasses import dataclass

from nighttrack.registry import Entry, Lazy, Registry

_LAYOUTS = "nighttrack.benchmarks.layouts"


@dataclass(frozen=True)
class FormatEntry(Entry):
    """A benchmark-format row: the :class:`~nighttrack.registry.Entry` fields plus what loading needs.

    The row's ``target`` is the reader, ``reader(where, attribute_names, skip_bad=False) ->
    list[TrackSequence]``: ``where`` is the folder or index file the detector returned, ``attribute_names``
    the flag names in file order (``[]``: unknown), sequences sorted by name, boxes 0-based (x, y, w, h)
    pixels, frames read lazily.

    Attributes:
        detect: ``detect(path) -> Path | None``: the folder or file the reader takes when ``path`` is in
            this format, else ``None``; it may raise a one-line ``MissingDataError`` for a half-written
            folder of its format (``data_seq/`` without ``anno/``).
        order: detection order, lowest first; the first row whose detector claims a path reads it (a
            narrower format, such as SynthDark's ``data_seq`` with its manifest, comes before the wider).
        check: ``check(root)`` run before reading (a generated folder against its manifest), or ``None``.
        layout: the layout name a loaded benchmark records (``Benchmark.layout``); ``""``: the row's name.
        benchmarks: the published benchmarks that ship in this format (kinds of ``datasets.json``, or
            ``"SynthDark"``).
        expects: what the detector looks for, for the error listing every format (``{name}``: the
            folder's name); ``""``: covered by another row's text.
        sample: ``sample(root) -> Path``: writes a tiny benchmark in this format under ``root`` and
            returns the path to load; the generated tests read every row's sample.
    """

    detect: Lazy | None = None
    order: int = 100
    check: Lazy | None = None
    layout: str = ""
    benchmarks: tuple[str, ...] = ()
    expects: str = ""
    sample: Lazy | None = None

    @property
    def layout_name(self) -> str:
        """The layout name a benchmark read by this row records."""
        return self.layout or self.name


FORMATS = Registry("benchmark format", FormatEntry)

FORMATS.add(
    "synthdark",
    f"{_LAYOUTS}:read_data_seq",
    help="a generated SynthDark folder: data_seq/ + anno/ + synthdark.json, checked against its manifest",
    detect=f"{_LAYOUTS}:detect_synthdark",
    order=10,
    # the SynthDark plug-in's own check, named (not imported): a deleted or miscounted file is an error
    check="nighttrack.synthdark.cache:check_synthdark_folder",
    layout="data_seq",
    benchmarks=("SynthDark",),
    sample="nighttrack.synthdark.generate:sample_benchmark",
)
FORMATS.add(
    "data_seq",
    f"{_LAYOUTS}:read_data_seq",
    help="data_seq/<seq>/* + anno/<seq>.txt (UAVDark135 layout A, DarkTrack2021, NAT2021, UAVDark70)",
    detect=f"{_LAYOUTS}:detect_data_seq",
    order=20,
    benchmarks=("UAVDark135", "DarkTrack2021", "NAT2021", "NAT2021-L", "UAVDark70"),
    expects="data_seq/+anno/",
    sample=f"{_LAYOUTS}:sample_data_seq",
)
FORMATS.add(
    "sequences",
    f"{_LAYOUTS}:read_sequences_layout",
    help="Sequences/<seq>/* + anno_revise/<seq>.txt (UAVDark135 layout B)",
    detect=f"{_LAYOUTS}:detect_sequences",
    order=30,
    benchmarks=("UAVDark135",),
    expects="Sequences/+anno_revise/",
    sample=f"{_LAYOUTS}:sample_sequences",
)
FORMATS.add(
    "pysot_json",
    f"{_LAYOUTS}:read_pysot_json",
    help="a pysot-toolkit JSON index <name>.json (img_names, gt_rect, attr)",
    detect=f"{_LAYOUTS}:detect_pysot_json",
    order=40,
    expects="{name}.json",
    sample=f"{_LAYOUTS}:sample_pysot_json",
)
FORMATS.add(
    "per_sequence",
    f"{_LAYOUTS}:read_per_sequence",
    help="<seq>/imgs/* + <seq>/groundtruth_rect.txt + <seq>/attributes.txt (UAVDark135 layout C, OTB-like)",
    detect=f"{_LAYOUTS}:detect_per_sequence",
    order=50,
    benchmarks=("UAVDark135",),
    expects="<seq>/imgs/+<seq>/groundtruth_rect.txt",
    sample=f"{_LAYOUTS}:sample_per_sequence",
)


def formats_in_order() -> list[FormatEntry]:
    """Every row, in detection order (then by name)."""
    return sorted(FORMATS.entries(), key=lambda e: (e.order, e.name))
