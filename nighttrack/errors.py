"""One family of errors. Each message says what was expected, what came, and what to do.

Every class also derives from the matching builtin, so ``except ValueError`` still catches a bad input.
The CLI turns any :class:`NightTrackError` into a one-line message and exit code 2, never a traceback;
any other :class:`OSError` into the one line of :func:`os_error_message` (exit code 2 or 1).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class NightTrackError(Exception):
    """Base of every error nighttrack raises on purpose."""


class UnknownNameError(NightTrackError, LookupError):
    """A name (tracker, enhancer, denoiser, benchmark, rule, preset, option) that is not registered."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        valid = sorted(valid)
        close = difflib.get_close_matches(str(name), valid, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        super().__init__(f"unknown {kind} '{name}'; valid: {', '.join(valid)}{hint}")
        self.kind, self.name, self.valid = kind, name, valid

    def __str__(self) -> str:  # LookupError would quote the message otherwise
        return self.args[0]


class InputContractError(NightTrackError, ValueError):
    """An input (tensor, frame, box, option value) outside what a function accepts."""


class CheckpointError(NightTrackError, ValueError):
    """A checkpoint that cannot be read (corrupt, wrong format, not a state_dict)."""


class CheckpointMismatchError(CheckpointError):
    """A checkpoint whose keys or shapes do not match the network it is loaded into."""


class MissingWeightsError(NightTrackError, FileNotFoundError):
    """Registered weights that are not on this machine; the message says where to get and put them."""


class MissingPackageError(NightTrackError, ImportError):
    """An optional package that a feature needs is not installed; the message says how to install it."""


class DataFormatError(NightTrackError, ValueError):
    """A data file (annotation, results, attributes, index) that does not parse; names file and line."""


class MissingDataError(NightTrackError, FileNotFoundError):
    """A file or folder a benchmark or dataset needs that is not there; names the path."""


class ConfigError(NightTrackError, ValueError):
    """A preset or configuration file with an unknown key or a value of the wrong type."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived: raised in the main thread by the CLI's signal handler.

    A :class:`KeyboardInterrupt`, so every clean-up that Ctrl-C runs (the pool's workers terminated,
    temporary files removed, finished work kept) runs for it too.
    """

    def __init__(self, signum: int):
        import signal

        self.signum = signum
        self.signame = signal.Signals(signum).name
        super().__init__(self.signame)


#: Longest quoted value in a message (characters); a longer one is cut and its length given.
QUOTE_LIMIT = 60
#: Longest message the CLI prints (characters); a longer one keeps its head and tail.
MESSAGE_LIMIT = 600


def quote(value: object, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters with the value's length given.

    ``quote("x" * 6_000_000)`` is ``'xxxx...' (6000000 characters)``: a bad 6 MB line still gives a
    one-line error of a few dozen characters.
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    size = len(value) if isinstance(value, (str, bytes)) else len(text)
    unit = "bytes" if isinstance(value, bytes) else "characters"
    return f"{text[:limit]}... ({size} {unit})"


def shorten_message(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """A message as one line of at most about ``limit`` characters: the head and tail kept, the middle
    replaced by its length (so the file named first and the advice at the end both survive)."""
    text = " ".join(text.split("\n"))
    if len(text) <= limit:
        return text
    head, tail = text[: limit * 2 // 3], text[-(limit // 3) :]
    return f"{head} ... [{len(text) - len(head) - len(tail)} characters cut] ... {tail}"


#: errno name -> (what to do, exit status): 2 for a path the user can change, 1 for a fault of the system.
_OS_ERROR_ADVICE: dict[str, tuple[str, int]] = {
    "EACCES": ("choose a folder you can write to (e.g. --results DIR) or change its permissions", 2),
    "EPERM": ("choose a folder you can write to (e.g. --results DIR) or change its permissions", 2),
    "EROFS": ("choose a folder on a writable file system (e.g. --results DIR)", 2),
    "ENOTDIR": ("a part of this path is a file, not a folder: choose another path or move the file", 2),
    "EISDIR": ("this path is a folder: give a file name", 2),
    "EEXIST": ("choose another path or remove what is there", 2),
    "ENAMETOOLONG": ("choose a shorter path", 2),
    "ELOOP": ("fix the symbolic links of this path", 2),
    "ENOENT": (
        "check the path; if it was there when the run started, it was moved or deleted meanwhile: "
        "rerun (finished work is kept)",
        2,
    ),
    "ENOSPC": ("free some space (or choose a folder on another disk) and rerun; finished work is kept", 1),
    "EDQUOT": ("free some space within your quota and rerun; finished work is kept", 1),
    "EMFILE": ("raise the limit (ulimit -n 4096) or use fewer --workers, and rerun", 1),
    "ENFILE": ("close other programs or use fewer --workers, and rerun", 1),
    "EIO": ("check the disk (e.g. dmesg) and rerun; finished work is kept", 1),
}


def _blocking_file(path: str) -> str | None:
    """The first part of ``path`` that exists and is not a folder (what ENOTDIR means), if any."""
    import os

    parts = os.path.normpath(path)
    while parts and parts != os.path.dirname(parts):
        parts = os.path.dirname(parts)
        if os.path.lexists(parts):
            return parts if not os.path.isdir(parts) else None
    return None


def os_error_message(exc: OSError) -> tuple[str, int]:
    """One line for an :class:`OSError` (the path, the system's own words, what to do) and the exit status.

    The status is 2 for a path the user can change (permission denied, read-only file system, not a
    folder, not found) and 1 for a fault of the system (no space left, too many open files, I/O error).
    """
    import errno as errno_mod

    name = errno_mod.errorcode.get(exc.errno, "") if isinstance(exc.errno, int) else ""
    what = exc.strerror or str(exc) or type(exc).__name__
    if name:
        what = f"{what} [{name}]"
    path = ""
    if exc.filename is not None:
        path = str(exc.filename)
        if getattr(exc, "filename2", None) is not None:
            path += f" -> {exc.filename2}"
    advice, status = _OS_ERROR_ADVICE.get(name, ("", 1))
    if name == "ENOTDIR" and exc.filename is not None:
        blocking = _blocking_file(str(exc.filename))
        if blocking:
            advice = f"{blocking} is a file, not a folder: choose another path or move that file"
    if not name and not exc.strerror:
        what = f"{type(exc).__name__}: {what}"
    text = f"{path}: {what}" if path else what
    return (f"{text}; {advice}" if advice else text), status
