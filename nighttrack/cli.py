"""The ``nighttrack`` command: a thin argparse layer over the library.

Each subcommand lives in ``nighttrack/commands/<name>.py`` and provides ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported only to build the parser
(they import nothing heavy at top level) and to run. Any :class:`~nighttrack.errors.NightTrackError`
becomes one line on stderr and exit status 2; Ctrl-C exits with 130 after the command has kept its
finished work.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from . import __version__
from .errors import NightTrackError

#: subcommand -> module under nighttrack.commands (the order is the order of ``--help``).
COMMANDS: dict[str, str] = {
    "eval": "eval",
    "report": "report",
    "ablate": "ablate",
    "train": "train",
    "bench": "bench",
    "track": "track",
    "data": "data",
    "audit": "audit",
    "enhance": "enhance",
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
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    parser.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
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
        p.set_defaults(_run=module.run)
    return parser


def _setup_logging(verbose: int, quiet: bool) -> None:
    level = logging.WARNING if quiet else (logging.DEBUG if verbose > 1 else logging.INFO)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if verbose < 2:
        for noisy in ("matplotlib", "PIL", "distributed", "asyncio"):
            logging.getLogger(noisy).setLevel(logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0 if args.command is None else 2
    _setup_logging(args.verbose, args.quiet)
    try:
        return int(args._run(args) or 0)
    except NightTrackError as exc:
        print(f"nighttrack: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("nighttrack: interrupted; finished work is kept", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
