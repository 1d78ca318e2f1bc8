"""The ``nighttrack`` command: a thin argparse layer over the library.

Each subcommand lives in ``nighttrack/commands/<name>.py`` and provides ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported only to build the parser
(they import nothing heavy at top level) and to run.

Every failure is one line on stderr, never a traceback (unless ``--debug`` or ``NIGHTTRACK_DEBUG=1``):

* a :class:`~nighttrack.errors.NightTrackError` (bad input): its message, exit status 2;
* any other :class:`OSError` (permission denied, not a folder, no space left, too many open files, ...):
  the path, the system's words and what to do (:func:`~nighttrack.errors.os_error_message`), exit status
  2 for a path the user can change, 1 for a fault;
* anything else (a bug): a one-line summary and the file the full traceback was written to (in the
  results folder when the command has one), exit status 1;
* Ctrl-C: exit status 130, after the command has kept its finished work.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .errors import NightTrackError, os_error_message

#: subcommand -> module under nighttrack.commands (the order is the order of ``--help``).
COMMANDS: dict[str, str] = {
    "eval": "eval",
    "report": "report",
    "figure": "figure",
    "import": "import_results",
    "ablate": "ablate",
    "study": "study",
    "train": "train",
    "bench": "bench",
    "track": "track",
    "export": "export",
    "data": "data",
    "audit": "audit",
    "enhance": "enhance",
    "enhance-eval": "enhance_eval",
    "denoise-eval": "denoise_eval",
}


def _command_module(name: str):
    return importlib.import_module(f"nighttrack.commands.{COMMANDS[name]}")


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="nighttrack",
        description="Nighttime UAV tracking: enhancer -> denoiser -> Siamese tracker, scored by OPE.",
    )
    parser.add_argument("--version", action="version", version=f"nighttrack {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="every INFO log line (-vv: debug)")
    parser.add_argument("-q", "--quiet", action="store_true", help="errors only")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of a failure (or NIGHTTRACK_DEBUG=1)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = _command_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != f"nighttrack.commands.{COMMANDS[name]}":
                raise
            continue  # a command whose module is not part of this build
        p = sub.add_parser(name, help=module.HELP, description=getattr(module, "DESCRIPTION", module.HELP))
        module.add_arguments(p)
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
        p.set_defaults(_run=module.run)
    return parser


def _debug(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get("NIGHTTRACK_DEBUG", "") not in ("", "0")


def _log_folders(args: argparse.Namespace) -> list[Path]:
    """Where a traceback may be written, best first: the results folder, the cache, the temp folder."""
    import tempfile

    folders = []
    results = getattr(args, "results", None)
    if isinstance(results, (str, os.PathLike)):
        folders.append(Path(results) / "logs")
    try:
        from .weights import nighttrack_home

        folders.append(nighttrack_home() / "logs")
    except Exception:  # noqa: BLE001 - never fail while reporting a failure
        pass
    folders.append(Path(tempfile.gettempdir()))
    return folders


def write_traceback(exc: BaseException, args: argparse.Namespace, argv: Sequence[str] | None) -> Path | None:
    """Write the full traceback of ``exc`` to a log file; returns its path (``None`` if none could be)."""
    import time
    import traceback

    stamp = time.strftime("%Y%m%d-%H%M%S")
    text = (
        f"nighttrack {__version__}, {time.strftime('%Y-%m-%dT%H:%M:%S')}\n"
        f"command: nighttrack {' '.join(sys.argv[1:] if argv is None else argv)}\n\n"
        + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    )
    for folder in _log_folders(args):
        path = folder / f"nighttrack-error-{stamp}-{os.getpid()}.log"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
        except OSError:
            continue
        return path
    return None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    from .allocator import keep_freed_memory
    from .logs import setup_logging

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0 if args.command is None else 2
    if args.quiet and getattr(args, "progress", False) is None:
        args.progress = False  # -q: errors only, no progress bar either
    undo_logging = setup_logging(args.verbose, args.quiet)
    keep_freed_memory()  # warm pages for every frame's tensors (about 1.2x per frame on the CPU)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("nighttrack: interrupted; finished work is kept", file=sys.stderr)
        return 130
    except Exception as exc:
        if _debug(args):
            raise
        if isinstance(exc, NightTrackError):
            print(f"nighttrack: error: {exc}", file=sys.stderr)
            return 2
        if isinstance(exc, BrokenPipeError) and exc.filename is None:  # `nighttrack ... | head`: quietly
            try:
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except (OSError, ValueError):
                pass
            return 141
        if isinstance(exc, OSError):
            message, status = os_error_message(exc)
            print(f"nighttrack: error: {message}", file=sys.stderr)
            return status
        where = write_traceback(exc, args, argv)
        tail = f"the full traceback is in {where}" if where else "rerun with --debug for the traceback"
        print(f"nighttrack: unexpected error: {_one_line(exc)} ({tail})", file=sys.stderr)
        return 1
    finally:
        undo_logging()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
