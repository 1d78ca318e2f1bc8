"""Where nighttrack writes: names that become path components, outputs kept inside their root.

One policy for every writer (the runner, ``import``, the data generators, ``enhance``):

* :func:`check_name`: a sequence, run (tracker), benchmark or prefix name becomes one file or folder
  name. It must be a non-empty string without ``/``, ``\\``, NUL or other control characters, not ``.``
  or ``..``, not starting with ``.`` (hidden, and the project's temporary files start with one), and at
  most :data:`MAX_NAME_BYTES` bytes in UTF-8 (the file system's 255 less the longest suffix added,
  ``_time.txt``). Other names are refused with a one-line error, never rewritten silently.
* :func:`inside`: the resolved path of what is written lies inside the resolved root (a symbolic link
  planted in a results folder cannot send a write elsewhere).
* :func:`temp_prefix`: a bounded prefix for temporary files and folders, so that a long (legal) name never
  makes its temporary name too long.
* :func:`check_replaceable` and :func:`check_not_input`: ``--force`` replaces only a folder the project
  wrote (its marker file present, nothing else in it), never the current folder or one above it; an
  output never lands on or inside its own input.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .errors import InputContractError, quote

#: Longest name (UTF-8 bytes) accepted as a path component: 255 (NAME_MAX of common file systems) less
#: ``len("_time.txt")``, the longest suffix the results layout adds.
MAX_NAME_BYTES = 246
#: Bytes of a name kept in a temporary file's or folder's prefix (the random part and ``.tmp`` follow).
TEMP_PREFIX_BYTES = 64


def name_problem(name: object, hidden_ok: bool = False) -> str | None:
    """Why ``name`` cannot be one path component (see the module docstring), or ``None`` when it can."""
    if not isinstance(name, str):
        return f"expected a string, got {type(name).__name__}"
    if not name:
        return "empty"
    if name in (".", ".."):
        return "'.' and '..' name folders, not files"
    if "/" in name or "\\" in name or (os.sep in name) or (os.altsep and os.altsep in name):
        return "holds a path separator"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return "holds a control character (NUL, newline, tab, ...)"
    if name.startswith(".") and not hidden_ok:
        return "starts with '.' (a hidden name)"
    size = len(name.encode("utf-8", "surrogateescape"))
    if size > MAX_NAME_BYTES:
        return f"{size} bytes long (at most {MAX_NAME_BYTES})"
    return None


def check_name(name: str, what: str, error: type[Exception] = InputContractError) -> str:
    """``name`` when it can be one file or folder name (see the module docstring); otherwise ``error``
    naming ``what`` (e.g. ``"sequence name"``, ``"--name"``) and the reason.

    Raises:
        ``error`` (:class:`InputContractError` by default): the name is refused.
    """
    problem = name_problem(name)
    if problem is not None:
        raise error(f"{what} {quote(name)}: not usable as a file name ({problem})")
    return name


def inside(root: str | os.PathLike, path: str | os.PathLike, what: str = "output") -> Path:
    """``path`` (unchanged) when its resolved form lies inside the resolved ``root``.

    Raises:
        InputContractError: ``path`` resolves outside ``root`` (e.g. through a symbolic link).
    """
    root_r = Path(root).resolve()
    path_r = Path(path).resolve()
    if path_r != root_r and root_r not in path_r.parents:
        raise InputContractError(f"{path}: {what} would be written outside {root} (resolves to {path_r})")
    return Path(path)


def shorten(name: str, max_bytes: int = TEMP_PREFIX_BYTES) -> str:
    """``name`` cut to ``max_bytes`` UTF-8 bytes at a character boundary (for names that get a suffix)."""
    return name.encode("utf-8", "surrogateescape")[:max_bytes].decode("utf-8", "ignore")


def temp_prefix(name: str) -> str:
    """``.<name>.`` with ``name`` cut to :data:`TEMP_PREFIX_BYTES` UTF-8 bytes (see :func:`shorten`)."""
    return f".{shorten(name)}."


def _is_cwd_or_above(path: Path) -> bool:
    cwd = Path.cwd().resolve()
    return path == cwd or path in cwd.parents


def check_output_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """The resolved ``path`` of an output folder that will be created or replaced as a whole.

    Raises:
        InputContractError: ``path`` is the current folder, one above it, or the file system's root.
    """
    resolved = Path(path).resolve()
    if _is_cwd_or_above(resolved) or resolved == resolved.parent:
        raise InputContractError(
            f"{option} {path}: is the current folder or one above it; choose a new folder (e.g. {option} "
            f"{Path(path) / 'out'})"
        )
    return resolved


def check_replaceable(
    folder: str | os.PathLike, marker: str, known: Iterable[str], option: str = "--out"
) -> None:
    """Refuse to delete ``folder`` unless the project wrote it: it holds ``marker`` and nothing but the
    ``known`` entries (top-level names). An empty folder is replaceable.

    Raises:
        InputContractError: the current folder (or above), no marker, or an entry the project did not
            write (named).
    """
    folder = Path(folder)
    check_output_dir(folder, option)
    if not folder.is_dir():
        if folder.exists():
            raise InputContractError(f"{option} {folder}: is a file, not a folder; choose another {option}")
        return
    entries = sorted(p.name for p in folder.iterdir())
    if not entries:
        return
    if marker not in entries:
        raise InputContractError(
            f"{option} {folder}: holds files nighttrack did not write (no {marker}); "
            f"choose another {option} or empty the folder yourself"
        )
    known = set(known) | {marker}
    unknown = [e for e in entries if e not in known]
    if unknown:
        raise InputContractError(
            f"{option} {folder}: holds {quote(unknown[0])}, which nighttrack did not write; move it or "
            f"choose another {option}"
        )


def check_not_input(src: str | os.PathLike, dst: str | os.PathLike, option: str = "OUTPUT") -> None:
    """Refuse an output ``dst`` that is its input ``src`` or lies inside the input folder.

    Raises:
        InputContractError: ``dst`` resolves to ``src`` or into it.
    """
    src_r, dst_r = Path(src).resolve(), Path(dst).resolve()
    if dst_r == src_r or (src_r.is_dir() and src_r in dst_r.parents):
        raise InputContractError(
            f"{option} {dst}: is the input {src} or inside it; write to another folder (inputs are never "
            "overwritten)"
        )
