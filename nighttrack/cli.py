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
* Ctrl-C: exit status 130, after the command has kept its finished work;
* SIGTERM or SIGHUP: handled as Ctrl-C (worker processes stopped, finished work kept), exit status
  128 + the signal number (143, 129).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from . import __version__
from .errors import NightTrackError, Terminated, os_error_message, shorten_message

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


#: Sphinx roles (``:class:`~a.b.C```) and literals (````x````) as the docstrings write them.
_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


def plain_help(text: str | None) -> str | None:
    """A help text without the docstrings' markup: ````x```` -> ``x``, ``:func:`~a.b.f``` -> ``f``
    (the last dotted part after ``~``, else the whole target), ```x``` -> ``'x'``."""
    if not text or text == argparse.SUPPRESS:
        return text

    def role(m: re.Match) -> str:
        target = m.group(1)
        return target.rsplit(".", 1)[-1] if m.group(0).split("`", 1)[1].startswith("~") else target

    text = _ROLE.sub(role, text)
    text = _LITERAL.sub(r"\1", text)
    return re.sub(r"`([^`]+)`", r"'\1'", text)


def _plain_parser(parser: argparse.ArgumentParser) -> None:
    """:func:`plain_help` on a parser's description and every option's help, sub-parsers included."""
    parser.description = plain_help(parser.description)
    for action in parser._actions:
        action.help = plain_help(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = plain_help(choice.help)
            for sub in dict.fromkeys(action.choices.values()):
                _plain_parser(sub)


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
    _plain_parser(parser)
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


#: Signals that end a command the way Ctrl-C does (workers stopped, finished work kept).
TERMINATING_SIGNALS = ("SIGTERM", "SIGHUP")


def _on_termination() -> Callable[[], None]:
    """Turn SIGTERM and SIGHUP into :class:`~nighttrack.errors.Terminated` in this (main) thread.

    The default action of both kills the process at once, so nothing stops its worker processes (they
    would live on, re-parented to PID 1). A repeated signal while the command cleans up is ignored.
    Returns the function that restores the previous handlers.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    received: list[int] = []

    def handler(signum, _frame):
        if received:
            return  # already ending: let the clean-up finish
        received.append(signum)
        raise Terminated(signum)

    previous = {}
    for name in TERMINATING_SIGNALS:
        number = getattr(signal, name, None)
        if number is not None and signal.getsignal(number) is not signal.SIG_IGN:  # nohup: stays ignored
            previous[number] = signal.signal(number, handler)

    def restore() -> None:
        for number, old in previous.items():
            signal.signal(number, old)

    return restore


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
    restore_signals = _on_termination()
    try:
        return int(args._run(args) or 0)
    except Terminated as exc:
        print(f"nighttrack: terminated by {exc.signame}; finished work is kept", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("nighttrack: interrupted; finished work is kept", file=sys.stderr)
        return 130
    except Exception as exc:
        if _debug(args):
            raise
        if isinstance(exc, NightTrackError):
            print(f"nighttrack: error: {shorten_message(str(exc))}", file=sys.stderr)
            return 2
        if isinstance(exc, BrokenPipeError) and exc.filename is None:  # `nighttrack ... | head`: quietly
            try:
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except (OSError, ValueError):
                pass
            return 141
        if isinstance(exc, OSError):
            message, status = os_error_message(exc)
            print(f"nighttrack: error: {shorten_message(message)}", file=sys.stderr)
            return status
        where = write_traceback(exc, args, argv)
        tail = f"the full traceback is in {where}" if where else "rerun with --debug for the traceback"
        print(f"nighttrack: unexpected error: {shorten_message(_one_line(exc))} ({tail})", file=sys.stderr)
        return 1
    finally:
        restore_signals()
        undo_logging()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
