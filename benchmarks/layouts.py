"""On-disk benchmark layouts and their readers (shared/specs/benchmarks.md §1).

* ``data_seq`` (UAVDark135 A, DarkTrack2021, NAT2021, NAT2021-L, UAVDark70, any such folder):
  images ``data_seq/<seq>/*``, ground truth ``anno/<seq>.txt``, optional attribute flags
  ``attributes/<seq>.txt`` or ``anno/att/<seq>.txt``.
* ``sequences`` (UAVDark135 B): ``Sequences/<seq>/*`` with ``anno_revise/<seq>.txt`` (else ``anno/``).
* ``per_sequence`` (UAVDark135 C, OTB-like): ``<seq>/imgs/*`` (or ``img/``),
  ``<seq>/groundtruth_rect.txt``, ``<seq>/attributes.txt``.
* ``pysot_json``: ``<name>.json``; image paths relative to its folder, ``gt_rect``, ``attr`` name lists.

Sequences are sorted by name (lexicographically, as the official loaders do); frames are the sorted
image file names of the sequence folder (they need not start at 1). A frame/annotation count mismatch is
logged, never fatal (the audit counts it).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from nighttrack.boxfile import read_box_file
from nighttrack.errors import DataFormatError, MissingDataError, NightTrackError, quote
from nighttrack.io import IMAGE_EXTENSIONS, read_input_text
from nighttrack.paths import check_name
from nighttrack.types import TrackSequence

log = logging.getLogger(__name__)

#: Annotation folders of the ``sequences`` layout, in order of preference.
SEQUENCES_ANNO_DIRS = ("anno_revise", "anno")
#: Image sub-folders of the ``per_sequence`` layout, in order of preference.
PER_SEQUENCE_IMAGE_DIRS = ("imgs", "img")
PER_SEQUENCE_GT = "groundtruth_rect.txt"
PER_SEQUENCE_ATTR = "attributes.txt"


def list_frames(folder: Path) -> list[Path]:
    """Image files of ``folder`` sorted by file name (zero-padded names sort in frame order)."""
    if not folder.is_dir():
        raise MissingDataError(f"{folder}: sequence image folder not found")
    frames = sorted(
        (p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file()),
        key=lambda p: p.name,
    )
    if not frames:
        raise DataFormatError(f"{folder}: empty sequence (no images)")
    return frames


def read_attribute_flags(path: Path, names: list[str]) -> dict[str, bool]:
    """Read one sequence's 0/1 flags (comma, tab or whitespace separated, one or several lines).

    Args:
        path: the flag file.
        names: attribute names in file order; when empty, names ``A0, A1, ...`` are made up.
    """
    tokens = read_input_text(path, "attribute file").replace(",", " ").replace("\t", " ").split()
    flags: list[bool] = []
    for tok in tokens:
        try:
            value = float(tok)
        except ValueError:
            raise DataFormatError(f"{path}:1: attribute flag {quote(tok)} is not 0 or 1") from None
        if value not in (0.0, 1.0):
            raise DataFormatError(f"{path}:1: attribute flag {quote(tok)} is not 0 or 1")
        flags.append(value == 1.0)
    if names and len(flags) != len(names):
        raise DataFormatError(
            f"{path}:1: expected {len(names)} attribute flags ({', '.join(names)}), got {len(flags)}"
        )
    names = names or [f"A{i}" for i in range(len(flags))]
    return dict(zip(names, flags))


def declared_attribute_names(root: Path) -> list[str]:
    """Attribute names a benchmark folder declares for its flag files, for kinds not in ``datasets.json``.

    Read from ``<root>/attribute_names.txt`` (names separated by commas or whitespace) or from the key
    ``attribute_names`` of a JSON manifest in ``<root>`` (as the SynthDark generator writes); else ``[]``.
    """
    txt = root / "attribute_names.txt"
    if txt.is_file():
        return read_input_text(txt, "attribute names file").replace(",", " ").split()
    for manifest in sorted(root.glob("*.json")):
        try:
            data = json.loads(read_input_text(manifest, "JSON manifest"))
        except (ValueError, OSError, RecursionError):  # DataFormatError is a ValueError: not a manifest
            continue
        names = data.get("attribute_names") if isinstance(data, dict) else None
        if isinstance(names, list) and names and all(isinstance(n, str) for n in names):
            return list(names)
    return []


def _check_lengths(name: str, frames: list[Path], gt: np.ndarray, gt_path: Path) -> None:
    if len(gt) == 0:
        raise DataFormatError(f"{gt_path}: empty annotation file")
    if len(frames) != len(gt):
        log.warning("%s: %d frames but %d annotation lines in %s", name, len(frames), len(gt), gt_path)


def _attributes_for(root: Path, name: str, names: list[str]) -> dict[str, bool]:
    for candidate in (root / "attributes" / f"{name}.txt", root / "anno" / "att" / f"{name}.txt"):
        if candidate.is_file():
            return read_attribute_flags(candidate, names)
    return {}


def _guarded(
    items: list[str], build: Callable[[str], TrackSequence], skip_bad: bool, source: Path
) -> Iterator[TrackSequence]:
    for item in items:
        try:
            # a sequence name becomes a results file name: refused unless it is one file name
            check_name(item, f"{source}: sequence", DataFormatError)
            yield build(item)
        except NightTrackError as exc:
            if not skip_bad:
                raise
            log.warning("skipping sequence %s: %s", quote(item), exc)


def _subdirs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))


def read_data_seq(
    root: Path,
    attribute_names: list[str],
    skip_bad: bool = False,
    images: str = "data_seq",
    anno: str = "anno",
) -> list[TrackSequence]:
    """``<root>/<images>/<seq>/*`` with ``<root>/<anno>/<seq>.txt`` (``data_seq`` and ``sequences``)."""
    image_root, anno_root = root / images, root / anno

    def build(name: str) -> TrackSequence:
        frames = list_frames(image_root / name)
        gt_path = anno_root / f"{name}.txt"
        gt = read_box_file(gt_path)
        _check_lengths(name, frames, gt, gt_path)
        return TrackSequence(name, frames, gt, _attributes_for(root, name, attribute_names))

    return list(_guarded(_subdirs(image_root), build, skip_bad, image_root))


def read_sequences_layout(
    root: Path, attribute_names: list[str], skip_bad: bool = False
) -> list[TrackSequence]:
    """UAVDark135 layout B: ``Sequences/<seq>/`` with ``anno_revise/<seq>.txt`` (else ``anno/``)."""
    anno = next((d for d in SEQUENCES_ANNO_DIRS if (root / d).is_dir()), None)
    if anno is None:
        raise MissingDataError(f"{root}: no annotation folder ({' or '.join(SEQUENCES_ANNO_DIRS)})")
    return read_data_seq(root, attribute_names, skip_bad, images="Sequences", anno=anno)


def read_per_sequence(root: Path, attribute_names: list[str], skip_bad: bool = False) -> list[TrackSequence]:
    """UAVDark135 layout C: ``<seq>/imgs/`` + ``<seq>/groundtruth_rect.txt`` + ``<seq>/attributes.txt``."""

    def build(name: str) -> TrackSequence:
        folder = root / name
        image_dir = next((folder / d for d in PER_SEQUENCE_IMAGE_DIRS if (folder / d).is_dir()), None)
        if image_dir is None:
            raise MissingDataError(f"{folder}: no image folder ({' or '.join(PER_SEQUENCE_IMAGE_DIRS)})")
        frames = list_frames(image_dir)
        gt_path = folder / PER_SEQUENCE_GT
        gt = read_box_file(gt_path)
        _check_lengths(name, frames, gt, gt_path)
        attr_path = folder / PER_SEQUENCE_ATTR
        attrs = read_attribute_flags(attr_path, attribute_names) if attr_path.is_file() else {}
        return TrackSequence(name, frames, gt, attrs)

    names = [n for n in _subdirs(root) if is_per_sequence_dir(root / n)]
    return list(_guarded(names, build, skip_bad, root))


def is_per_sequence_dir(folder: Path) -> bool:
    """True when ``folder`` looks like one sequence of layout C."""
    return (folder / PER_SEQUENCE_GT).is_file() or any((folder / d).is_dir() for d in PER_SEQUENCE_IMAGE_DIRS)


def load_json_index(path: Path) -> dict:
    """Parse a pysot JSON index, accepting bare ``NaN``/``Infinity`` tokens; errors name file and line."""
    text = read_input_text(path, "JSON index")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{path}:{exc.lineno}: invalid JSON index ({exc.msg})") from None
    except RecursionError:
        raise DataFormatError(f"{path}: JSON index nested too deeply to be a pysot index") from None
    if not isinstance(data, dict):
        raise DataFormatError(f"{path}:1: expected an object keyed by sequence name")
    return data


def _type_name(value: object) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null",
            int: "a number", float: "a number"}.get(type(value), type(value).__name__)  # fmt: skip


def _json_boxes(rows: object, where: str) -> np.ndarray:
    """``gt_rect`` as N x 4 float64: each row [x, y, w, h] of numbers (``[]``, ``null``: NaN; no inf)."""
    shape = f"{where}: key 'gt_rect' must be a list of [x, y, w, h]"
    if not isinstance(rows, list):
        raise DataFormatError(f"{shape}, got {_type_name(rows)}")
    out = np.empty((len(rows), 4), dtype=np.float64)
    for i, row in enumerate(rows):
        if row is None or row == []:
            out[i] = np.nan
            continue
        if (
            not isinstance(row, list)
            or len(row) != 4
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)
        ):
            raise DataFormatError(f"{shape}; row {i} is {quote(row)}")
        if any(np.isinf(v) for v in row):
            raise DataFormatError(f"{where}: gt_rect row {i} holds an infinite value: {quote(row)}")
        out[i] = row
    return out


def _json_strings(value: object, key: str, where: str, what: str) -> list[str]:
    if not isinstance(value, list):
        raise DataFormatError(f"{where}: key '{key}' must be a list of {what}, got {_type_name(value)}")
    for i, item in enumerate(value):
        if not isinstance(item, str):
            raise DataFormatError(
                f"{where}: key '{key}' must be a list of {what}; item {i} is {_type_name(item)}"
            )
    return value


def read_pysot_json(path: Path, attribute_names: list[str], skip_bad: bool = False) -> list[TrackSequence]:
    """A pysot-toolkit JSON index ``<name>.json``: image paths relative to its folder (the reader of the
    ``pysot_json`` row). Every sequence gets the same attribute names: ``attribute_names`` if given, else
    the union of the ``attr`` lists in first-seen order."""
    data = load_json_index(path)
    root = path.parent
    seen: list[str] = list(attribute_names)

    def build(name: str) -> TrackSequence:
        record = data[name]
        where = f"{path}: sequence '{name}'"
        if not isinstance(record, dict):
            raise DataFormatError(f"{where}: expected an object")
        for key in ("img_names", "gt_rect"):
            if key not in record:
                raise DataFormatError(f"{where}: missing key '{key}'")
        frames = [root / p for p in _json_strings(record["img_names"], "img_names", where, "image paths")]
        if not frames:
            raise DataFormatError(f"{where}: empty sequence (no img_names)")
        gt = _json_boxes(record["gt_rect"], where)
        if len(frames) != len(gt):
            log.warning("%s: %d img_names but %d gt_rect rows", where, len(frames), len(gt))
        attr = record.get("attr")
        attrs = [] if attr is None else _json_strings(attr, "attr", where, "attribute names")
        for a in attrs:
            if a not in seen:
                seen.append(a)
        return TrackSequence(name, frames, gt, {a: True for a in attrs})

    sequences = list(_guarded(sorted(data), build, skip_bad, path))
    for seq in sequences:  # every sequence knows every flag
        seq.attributes = {a: seq.attributes.get(a, False) for a in seen}
    return sequences


# Detectors of the rows of ``benchmarks/family.py``: ``detect(path) -> Path | None``, the folder or file the
# row's reader takes, or ``None`` when ``path`` is not in that format.


def _from_parent(path: Path, folder: str) -> Path:
    """A path to a format's image folder itself (``<root>/data_seq``) is read from its parent."""
    return path.parent if path.name == folder and path.parent.is_dir() else path


def detect_data_seq(path: Path) -> Path | None:
    """``<root>`` holding ``data_seq/`` (and ``anno/``: else a one-line ``MissingDataError``)."""
    if not path.is_dir():
        return None
    root = _from_parent(path, "data_seq")
    if not (root / "data_seq").is_dir():
        return None
    if not (root / "anno").is_dir():
        raise MissingDataError(f"{root / 'anno'}: annotation folder not found (data_seq/ has no anno/)")
    return root


def detect_synthdark(path: Path) -> Path | None:
    """A ``data_seq`` folder with the SynthDark generator's manifest ``synthdark.json`` beside it."""
    root = detect_data_seq(path)
    return root if root is not None and (root / "synthdark.json").is_file() else None


def detect_sequences(path: Path) -> Path | None:
    """``<root>`` holding ``Sequences/`` (UAVDark135 layout B)."""
    if not path.is_dir():
        return None
    root = _from_parent(path, "Sequences")
    return root if (root / "Sequences").is_dir() else None


def detect_pysot_json(path: Path) -> Path | None:
    """A ``.json`` file, or the index ``<folder>/<folder name>.json``."""
    if path.is_file():
        return path if path.suffix.lower() == ".json" else None
    index = path / f"{path.name}.json"
    return index if index.is_file() else None


def detect_per_sequence(path: Path) -> Path | None:
    """A folder with at least one sequence folder of layout C (:func:`is_per_sequence_dir`)."""
    if not path.is_dir():
        return None
    return path if any(is_per_sequence_dir(p) for p in path.iterdir() if p.is_dir()) else None


# Samples of the rows of ``benchmarks/family.py``: ``sample(root) -> Path`` writes a tiny benchmark in the
# row's format under ``root`` (two sequences of three frames, fixed boxes) and returns the path to load;
# the generated tests (tests/core/test_family_tables.py) read every row's sample.

#: Ground truth of every sample sequence, (x, y, w, h) pixels.
SAMPLE_BOXES = ((4.0, 5.0, 10.0, 8.0), (5.0, 5.0, 10.0, 8.0), (6.0, 6.0, 11.0, 8.0))
SAMPLE_SEQUENCES = ("seq_a", "seq_b")


def write_sample_frames(folder: Path, count: int = len(SAMPLE_BOXES), pattern: str = "{:05d}.jpg") -> None:
    """``count`` small grey JPEG frames (32 x 24 px) named ``pattern.format(1..count)`` in ``folder``."""
    import cv2

    folder.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        cv2.imwrite(str(folder / pattern.format(i + 1)), np.full((24, 32, 3), 40 + 20 * i, np.uint8))


def write_sample_boxes(path: Path) -> None:
    """:data:`SAMPLE_BOXES`, one ``x,y,w,h`` line each."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(",".join(f"{v:g}" for v in box) + "\n" for box in SAMPLE_BOXES), encoding="utf-8")


def sample_data_seq(root: Path, images: str = "data_seq", anno: str = "anno") -> Path:
    """``<root>/sample/<images>/<seq>/*.jpg`` + ``<anno>/<seq>.txt``."""
    out = root / "sample"
    for name in SAMPLE_SEQUENCES:
        write_sample_frames(out / images / name)
        write_sample_boxes(out / anno / f"{name}.txt")
    return out


def sample_sequences(root: Path) -> Path:
    """UAVDark135 layout B: ``Sequences/`` + ``anno_revise/``."""
    return sample_data_seq(root, images="Sequences", anno="anno_revise")


def sample_per_sequence(root: Path) -> Path:
    """UAVDark135 layout C: ``<seq>/imgs/`` + ``<seq>/groundtruth_rect.txt``."""
    out = root / "sample"
    for name in SAMPLE_SEQUENCES:
        write_sample_frames(out / name / "imgs")
        write_sample_boxes(out / name / PER_SEQUENCE_GT)
    return out


def sample_pysot_json(root: Path) -> Path:
    """A pysot index ``sample/sample.json`` with its frames beside it."""
    out = root / "sample"
    index = {}
    for name in SAMPLE_SEQUENCES:
        write_sample_frames(out / name)
        frames = [f"{name}/{i + 1:05d}.jpg" for i in range(len(SAMPLE_BOXES))]
        index[name] = {"img_names": frames, "gt_rect": [list(b) for b in SAMPLE_BOXES], "attr": []}
    (out / "sample.json").write_text(json.dumps(index), encoding="utf-8")
    return out / "sample.json"
