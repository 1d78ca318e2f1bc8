"""Benchmark audit (spec §1.2, §8.6): the ground-truth rows on which the rule sets disagree.

Per sequence: frames, annotation rows, NaN rows, infinite rows (a benchmark built in memory; files
with them do not load), all-zero rows, rows with w <= 0 or h <= 0, rows with
x <= 0 or y <= 0 (targets touching the left/top border), the frame/annotation count mismatch, missing
images (files listed but absent, or gaps in the numbering of the frame names) and unreadable images
(empty files or files whose header is not an image; with ``decode=True`` every frame is decoded).

For UAVDark135 and DarkTrack2021 the audit also compares with the public facts of
``sequence_facts.csv`` (spec §1.2-§1.3, from shared/specs): the frame count of the published raw
results of each sequence and its first-frame box, and lists the sequences missing or unknown. This tells
which on-disk version one has (DarkTrack2021 ``person_9``: 342 frames in SCT's results, 298 in
CGDenoiser's).
"""

from __future__ import annotations

import csv
import logging
import re
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from nighttrack.tables import text_table

from .benchmark import Benchmark

log = logging.getLogger(__name__)

#: File signatures accepted as image headers.
IMAGE_MAGIC = (
    b"\xff\xd8\xff",  # JPEG
    b"\x89PNG\r\n\x1a\n",  # PNG
    b"BM",  # BMP
    b"II*\x00",  # TIFF little endian
    b"MM\x00*",  # TIFF big endian
    b"RIFF",  # WebP
)
#: Counters reported per sequence, in table order.
COUNTERS = (
    "nan_rows",
    "infinite_rows",
    "zero_rows",
    "nonpositive_size",
    "nonpositive_origin",
    "missing_images",
    "unreadable_images",
)


#: Counter -> (singular, plural) words of :meth:`SequenceAudit.problems`.
_PROBLEM_WORDS = {
    "nan_rows": ("NaN row", "NaN rows"),
    "infinite_rows": ("infinite row", "infinite rows"),
    "zero_rows": ("all-zero row", "all-zero rows"),
    "nonpositive_size": ("row with w/h<=0", "rows with w/h<=0"),
    "nonpositive_origin": ("row with x/y<=0", "rows with x/y<=0"),
    "missing_images": ("missing image", "missing images"),
    "unreadable_images": ("unreadable image", "unreadable images"),
}


@lru_cache(maxsize=1)
def sequence_facts() -> dict[str, dict[str, tuple[int, tuple[float, float, float, float]]]]:
    """Dataset -> sequence -> (frames in the published results, first-frame GT box), from the CSV."""
    text = resources.files(__package__).joinpath("sequence_facts.csv").read_text(encoding="utf-8")
    out: dict[str, dict] = {}
    for row in csv.DictReader(text.splitlines()):
        box = tuple(float(row[k]) for k in ("init_x", "init_y", "init_w", "init_h"))
        out.setdefault(row["dataset"], {})[row["sequence"]] = (int(row["n_frames_sct_results"]), box)
    return out


@dataclass
class SequenceAudit:
    """Counts for one sequence; ``mismatch`` = frames - annotation rows; ``known_frames`` and
    ``init_box_matches``: the published facts (``None`` for benchmarks without facts)."""

    name: str
    frames: int
    annotations: int
    nan_rows: int = 0
    infinite_rows: int = 0
    zero_rows: int = 0
    nonpositive_size: int = 0
    nonpositive_origin: int = 0
    missing_images: int = 0
    unreadable_images: int = 0
    known_frames: int | None = None
    init_box_matches: bool | None = None

    @property
    def mismatch(self) -> int:
        return self.frames - self.annotations

    @property
    def matches_facts(self) -> bool:
        """False when the published frame count or first box differs from this copy."""
        if self.known_frames is None:
            return True
        return self.known_frames == self.annotations and bool(self.init_box_matches)

    @property
    def clean(self) -> bool:
        return self.mismatch == 0 and self.matches_facts and not any(getattr(self, c) for c in COUNTERS)

    def problems(self) -> list[str]:
        """What is wrong, in words (``[]`` when :attr:`clean`), e.g. ``["2 NaN rows", "1 missing image"]``."""
        out = []
        if self.mismatch:
            more, fewer = ("frames", "annotations") if self.mismatch > 0 else ("annotations", "frames")
            out.append(f"{abs(self.mismatch)} more {more} than {fewer}")
        for counter, (one, many) in _PROBLEM_WORDS.items():
            n = getattr(self, counter)
            if n:
                out.append(f"{n} {one if n == 1 else many}")
        if self.known_frames is not None and self.known_frames != self.annotations:
            out.append(f"published with {self.known_frames} frames")
        if self.init_box_matches is False:
            out.append("first box differs from the published one")
        return out


@dataclass
class AuditReport:
    """The audit of one benchmark; :meth:`table` prints it."""

    benchmark: str
    sequences: list[SequenceAudit] = field(default_factory=list)
    facts_of: str | None = None
    missing_sequences: list[str] = field(default_factory=list)
    unknown_sequences: list[str] = field(default_factory=list)

    def totals(self) -> dict[str, int]:
        """Sums over sequences, plus ``mismatched_sequences``."""
        out = {
            k: int(sum(getattr(s, k) for s in self.sequences)) for k in ("frames", "annotations", *COUNTERS)
        }
        out["mismatched_sequences"] = sum(1 for s in self.sequences if s.mismatch)
        out["sequences"] = len(self.sequences)
        if self.facts_of:
            out["differ_from_facts"] = sum(1 for s in self.sequences if not s.matches_facts)
            out["missing_sequences"] = len(self.missing_sequences)
            out["unknown_sequences"] = len(self.unknown_sequences)
        return out

    def table(self, all_sequences: bool = False) -> str:
        """Text table: the sequences with anything to report (all with ``all_sequences``) and a total.

        The last column says what is wrong with each sequence, or ``ok``.
        """
        headers = ["Sequence", "Frames", "Annos", "Mismatch", "NaN", "Inf", "Zero", "w/h<=0", "x/y<=0",
                   "Missing", "Unreadable"]  # fmt: skip
        facts = self.facts_of is not None
        if facts:
            headers += ["Published", "Init box"]
        headers.append("Problems")
        rows = []
        for s in self.sequences:
            if all_sequences or not s.clean:
                row = [s.name, str(s.frames), str(s.annotations), str(s.mismatch),
                       *(str(getattr(s, c)) for c in COUNTERS)]  # fmt: skip
                if facts:
                    same = {None: "-", True: "same", False: "differs"}[s.init_box_matches]
                    row += ["-" if s.known_frames is None else str(s.known_frames), same]
                rows.append([*row, ", ".join(s.problems()) or "ok"])
        t = self.totals()
        total = [f"TOTAL ({t['sequences']} seq.)", str(t["frames"]), str(t["annotations"]),
                 f"{t['mismatched_sequences']} seq.", *(str(t[c]) for c in COUNTERS)]  # fmt: skip
        if facts:
            total += [f"{t['differ_from_facts']} differ", ""]
        bad = sum(1 for s in self.sequences if not s.clean)
        rows.append([*total, f"{bad} seq. with problems" if bad else "ok"])
        width = max(len(r[-1]) for r in [headers, *rows])  # the words read best left-aligned
        headers[-1] = headers[-1].ljust(width)
        for r in rows:
            r[-1] = r[-1].ljust(width)
        text = text_table(headers, rows, title=f"Audit of {self.benchmark}")
        if facts and self.missing_sequences:
            text += f"\nnot on disk ({len(self.missing_sequences)} of {self.facts_of}): " + ", ".join(
                self.missing_sequences
            )
        if facts and self.unknown_sequences:
            text += f"\nnot in {self.facts_of}: " + ", ".join(self.unknown_sequences)
        return text

    def to_dict(self) -> dict:
        """JSON-ready: ``benchmark``, ``totals``, ``sequences`` (every sequence: its counts, ``mismatch``,
        ``problems`` in words and ``ok``)."""
        return {
            "benchmark": self.benchmark,
            "facts_of": self.facts_of,
            "missing_sequences": list(self.missing_sequences),
            "unknown_sequences": list(self.unknown_sequences),
            "totals": self.totals(),
            "sequences": {
                s.name: {**asdict(s), "mismatch": s.mismatch, "problems": s.problems(), "ok": s.clean}
                for s in self.sequences
            },
        }


def _numbering_gaps(frames: list[Path]) -> int:
    numbers = []
    for p in frames:
        m = re.search(r"(\d+)$", p.stem)
        if not m:
            return 0
        numbers.append(int(m.group(1)))
    if len(numbers) < 2:
        return 0
    span = max(numbers) - min(numbers) + 1
    return span - len(set(numbers))


def _readable(path: Path, decode: bool) -> bool:
    if decode:  # as a run reads it: strictly (a truncated frame is unreadable)
        from nighttrack.errors import NightTrackError
        from nighttrack.io import read_image

        try:
            read_image(path)
        except (NightTrackError, OSError):
            return False
        return True
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError:
        return False
    return any(head.startswith(m) for m in IMAGE_MAGIC)


def audit_benchmark(benchmark: Benchmark, check_images: bool = True, decode: bool = False) -> AuditReport:
    """Count the ground-truth and image problems of every sequence.

    Args:
        benchmark: from :func:`~nighttrack.benchmarks.load_benchmark`.
        check_images: check that each frame exists and has an image header (cheap).
        decode: decode every frame with OpenCV instead (slow on large benchmarks).
    """
    audit = AuditReport(benchmark.name)
    facts = sequence_facts().get(benchmark.kind or "")
    if facts:
        audit.facts_of = benchmark.kind
        audit.missing_sequences = sorted(set(facts) - set(benchmark.names()))
        audit.unknown_sequences = sorted(set(benchmark.names()) - set(facts))
    for seq in benchmark.sequences:
        gt = np.asarray(seq.groundtruth, dtype=np.float64)
        nan = np.isnan(gt).any(axis=1)
        inf = np.isinf(gt).any(axis=1) & ~nan
        finite = gt[~nan & ~inf]
        a = SequenceAudit(
            seq.name,
            frames=len(seq.frames),
            annotations=len(gt),
            nan_rows=int(nan.sum()),
            infinite_rows=int(inf.sum()),
            zero_rows=int((finite == 0).all(axis=1).sum()),
            nonpositive_size=int(((finite[:, 2] <= 0) | (finite[:, 3] <= 0)).sum()),
            nonpositive_origin=int(((finite[:, 0] <= 0) | (finite[:, 1] <= 0)).sum()),
        )
        if facts and seq.name in facts:
            a.known_frames, box = facts[seq.name]
            a.init_box_matches = bool(len(gt)) and bool(np.array_equal(gt[0], box))
        a.missing_images = _numbering_gaps(seq.frames)
        if check_images or decode:
            for p in seq.frames:
                if not p.is_file():
                    a.missing_images += 1
                elif not _readable(p, decode):
                    a.unreadable_images += 1
        audit.sequences.append(a)
    return audit


def groundtruth_note(benchmark: Benchmark) -> str:
    """One line: the GT rows on which the rule sets disagree (spec §8.6: print the audit with a report)."""
    t = audit_benchmark(benchmark, check_images=False).totals()
    return (
        f"ground truth: {t['annotations']} rows, {t['nan_rows']} NaN, {t['zero_rows']} all-zero, "
        f"{t['nonpositive_size']} with w or h <= 0, {t['nonpositive_origin']} with x or y <= 0 "
        "(the rule sets differ only on these; see nighttrack audit)"
    )
