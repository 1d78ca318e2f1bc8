"""Is a generated SynthDark folder what its manifest says, and what this generator would write?

:func:`verify_benchmark_cache` lists the problems of a folder written by
:func:`~nighttrack.synthdark.generate_benchmark`, from its own manifest (``synthdark.json``):

* no manifest, an unreadable one, or one written by another generator version (the same seed would now
  render other frames), or (for the default cache) another preset or seed or other preset values;
* a sequence of the manifest without its annotation or attribute file (night or ``day/``), with another
  number of annotation lines, or without exactly its frames ``00001.jpg`` ... in ``data_seq/`` and
  ``day/data_seq/`` (a deleted or empty frame); a sequence folder the manifest does not list;
* a temporary folder left beside it by an interrupted generation (``.<name>.*``).

``default_benchmark`` regenerates a cache with problems; :func:`check_synthdark_folder` (called by
``load_benchmark`` for any folder holding a ``synthdark.json``) raises a one-line error saying how to
regenerate a damaged folder. It reads only names, sizes and the small text files (fast on ``mini``).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

MANIFEST = "synthdark.json"
#: The generator's version: bumped when the same seed would render different frames; a cached benchmark
#: of another version is rebuilt. Kept here, with the manifest it is checked against, so that this check
#: does not import the generator (which imports this module).
GENERATOR_VERSION = 9
#: Problems beyond this many are summarised as "... and N more".
MAX_LISTED = 5


def current_version() -> int:
    """The generator version of this build (read when called: a patched :data:`GENERATOR_VERSION` counts)."""
    return int(GENERATOR_VERSION)


def read_manifest(root: str | os.PathLike) -> dict[str, Any] | None:
    """The folder's manifest, or ``None`` when it is absent or unreadable."""
    from nighttrack.io import read_input_text

    try:
        data = json.loads(read_input_text(Path(root) / MANIFEST, "SynthDark manifest"))
    except (OSError, ValueError, RecursionError):  # not there, not a regular file, not JSON
        return None
    return data if isinstance(data, dict) else None


def leftover_temp_folders(root: str | os.PathLike) -> list[Path]:
    """Temporary folders an interrupted generation of ``root`` left beside it (``.<name>.*``)."""
    root = Path(root)
    try:
        entries = list(root.parent.iterdir())
    except OSError:
        return []
    prefix = f".{root.name}."
    return sorted(p for p in entries if p.name.startswith(prefix) and p.is_dir())


def remove_leftovers(root: str | os.PathLike) -> list[Path]:
    """Delete :func:`leftover_temp_folders` (only while no generation of ``root`` runs); returns them."""
    gone = leftover_temp_folders(root)
    for p in gone:
        shutil.rmtree(p, ignore_errors=True)
    return gone


def _frames_problem(folder: Path, n: int) -> str | None:
    """What is wrong with the frames ``00001.jpg`` ... ``<n>.jpg`` of ``folder`` (None: all there)."""
    try:
        entries = {e.name: e for e in os.scandir(folder)}
    except FileNotFoundError:
        return "folder missing"
    except NotADirectoryError:
        return "not a folder"
    expected = [f"{t:05d}.jpg" for t in range(1, n + 1)]
    missing = [name for name in expected if name not in entries]
    if missing:
        return f"{len(missing)} of {n} frames missing (first {missing[0]})"
    extra = sorted(set(entries) - set(expected))
    if extra:
        return f"{len(extra)} frames the manifest does not list (first {extra[0]})"
    empty = [name for name in expected if entries[name].stat().st_size == 0]
    if empty:
        return f"{len(empty)} empty frames (first {empty[0]})"
    return None


def _lines(path: Path) -> int | None:
    from nighttrack.io import read_input_text

    try:
        return len(read_input_text(path, "annotation file").splitlines())
    except (OSError, ValueError):  # not there, not a regular file, not text
        return None


def _sequence_problems(root: Path, record: dict[str, Any]) -> list[str]:
    name, n = str(record.get("name")), record.get("frames")
    if not isinstance(n, int) or n < 1:
        return [f"{root / MANIFEST}: sequence {name} has no frame count"]
    problems = []
    for base in (root, root / "day"):
        anno = base / "anno" / f"{name}.txt"
        lines = _lines(anno)
        if lines is None:
            problems.append(f"{anno}: missing")
        elif lines != n:
            problems.append(f"{anno}: {lines} lines for {n} frames")
        att = base / "anno" / "att" / f"{name}.txt"
        if not att.is_file():
            problems.append(f"{att}: missing")
        frames = base / "data_seq" / name
        problem = _frames_problem(frames, n)
        if problem:
            problems.append(f"{frames}: {problem}")
    return problems


def verify_benchmark_cache(
    root: str | os.PathLike,
    preset: str | None = None,
    seed: int | None = None,
    check_version: bool = True,
    check_leftovers: bool = True,
) -> list[str]:
    """The problems of a generated SynthDark folder (empty list: complete and current).

    Args:
        root: the folder (e.g. ``$NIGHTTRACK_HOME/benchmarks/synthdark-mini``).
        preset, seed: when given, the manifest must name this preset (with its current values) and seed.
        check_version: the manifest's generator version must be this build's.
        check_leftovers: a temporary folder of an interrupted generation beside ``root`` is a problem.

    Returns:
        One line per problem, each naming the file or folder.
    """
    root = Path(root)
    problems: list[str] = []
    if check_leftovers:
        problems += [f"{p}: left by an interrupted generation" for p in leftover_temp_folders(root)]
    if not root.is_dir():
        return [f"{root}: not generated", *problems]
    manifest = read_manifest(root)
    if manifest is None:
        state = "unreadable" if (root / MANIFEST).exists() else "missing"
        return [f"{root / MANIFEST}: {state} (generation interrupted or files deleted)", *problems]
    if check_version and manifest.get("version") != current_version():
        problems.append(
            f"{root / MANIFEST}: written by generator version {manifest.get('version')}, "
            f"this is version {current_version()} (the same seed now renders other frames)"
        )
    if preset is not None and manifest.get("preset") != preset:
        problems.append(f"{root / MANIFEST}: preset {manifest.get('preset')!r}, expected {preset!r}")
    elif preset is not None:
        from .presets import load_preset

        current = json.loads(json.dumps(load_preset(preset).to_dict()))
        if manifest.get("preset_values") != current:
            problems.append(f"{root / MANIFEST}: the values of preset {preset!r} have changed since")
    if seed is not None and manifest.get("seed") != seed:
        problems.append(f"{root / MANIFEST}: seed {manifest.get('seed')!r}, expected {seed}")
    records = manifest.get("sequences")
    if not isinstance(records, list) or not records:
        return [*problems, f"{root / MANIFEST}: lists no sequences"]
    for record in records:
        problems += _sequence_problems(root, record if isinstance(record, dict) else {})
    listed = {str(r.get("name")) for r in records if isinstance(r, dict)}
    for base in (root, root / "day"):
        try:
            on_disk = {p.name for p in (base / "data_seq").iterdir() if p.is_dir()}
        except OSError:
            continue
        problems += [f"{base / 'data_seq' / n}: not in the manifest" for n in sorted(on_disk - listed)]
    return problems


def summarise(problems: list[str], most: int = MAX_LISTED) -> str:
    """The first ``most`` problems on one line, then how many more."""
    head = "; ".join(problems[:most])
    return head + (f"; and {len(problems) - most} more" if len(problems) > most else "")


def regenerate_command(root: str | os.PathLike, manifest: dict[str, Any] | None = None) -> str:
    """The ``nighttrack data synth-benchmark`` command line that writes ``root`` again."""
    manifest = manifest if manifest is not None else (read_manifest(root) or {})
    parts = ["nighttrack data synth-benchmark", f"--out {root}"]
    if manifest.get("preset"):
        parts.append(f"--preset {manifest['preset']}")
    if manifest.get("seed") is not None:
        parts.append(f"--seed {manifest['seed']}")
    records = manifest.get("sequences")
    if isinstance(records, list) and records:
        parts.append(f"--sequences {len(records)}")
    size = manifest.get("size")
    if isinstance(size, list) and len(size) == 2:
        parts.append(f"--size {size[0]}x{size[1]}")
    if manifest.get("light") is not None:
        parts.append(f"--light {manifest['light']}")
    if manifest.get("shot_model"):
        parts.append(f"--shot-model {manifest['shot_model']}")
    return " ".join([*parts, "--force"])


def check_synthdark_folder(root: str | os.PathLike) -> None:
    """For a folder read as a benchmark that holds a SynthDark manifest: raise if files are missing.

    A folder of another generator version is still self-consistent: it is read, with a warning.

    Raises:
        DataFormatError: files listed by the manifest are missing, empty or miscounted (one line: the
            first problems and the command that regenerates the folder).
    """
    from nighttrack.errors import DataFormatError

    root = Path(root)
    manifest = read_manifest(root)
    if manifest is None or "sequences" not in manifest:
        return  # not a SynthDark folder (or not one we can check): read it as any other
    problems = verify_benchmark_cache(root, check_version=False, check_leftovers=False)
    if problems:
        raise DataFormatError(
            f"{root}: damaged SynthDark benchmark ({summarise(problems, 3)}); "
            f"regenerate it: {regenerate_command(root, manifest)}"
        )
    if manifest.get("version") != current_version():
        log.warning(
            "%s: SynthDark generator version %s, this is version %s (the same seed now renders other "
            "frames); to compare with new results regenerate it: %s",
            root,
            manifest.get("version"),
            current_version(),
            regenerate_command(root, manifest),
        )
