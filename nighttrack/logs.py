"""The log: for a person by default, ``-v`` for every INFO line, ``-vv`` for debug, ``-q`` for errors only.

By default only warnings, errors and the INFO lines a person wants are shown: those logged with
``extra=PERSON`` (e.g. "generating the SynthDark benchmark (first use)") or ``extra=ONCE`` (e.g. each
weights file loaded). An ``ONCE`` line is shown once per run, in every mode: the filter remembers what it
has shown, and worker processes forked by the runner inherit that memory (the parent loads every chain's
weights before the workers start), so "loaded <weights>" is not repeated per worker.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Callable, Iterator

#: ``extra=`` of an INFO line shown by default (not only with ``-v``).
PERSON = {"person": True}
#: ``extra=`` of a line shown by default and once per run (identical repeats are dropped).
ONCE = {"person": True, "once": True}

FORMAT = "%(levelname)s %(name)s: %(message)s"
#: Third-party loggers kept at WARNING unless -vv.
NOISY = ("matplotlib", "PIL", "distributed", "asyncio")


class _StderrHandler(logging.StreamHandler):
    """A handler writing to whatever ``sys.stderr`` is now (a test's capture, a redirected stream)."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property
    def stream(self):  # type: ignore[override]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


class RunFilter(logging.Filter):
    """Drops records below ``level`` unless marked ``person`` (and ``person`` lines are wanted), and
    repeats of records marked ``once``."""

    def __init__(self, level: int, person: bool = True):
        super().__init__()
        self.level, self.person = level, person
        self.seen: set[tuple[str, int, str]] = set()

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < self.level and not (self.person and getattr(record, "person", False)):
            return False
        if getattr(record, "once", False):
            key = (record.name, record.levelno, record.getMessage())
            if key in self.seen:
                return False
            self.seen.add(key)
        return True


def level_for(verbose: int, quiet: bool) -> int:
    """The level shown: ERROR with ``quiet``, WARNING by default, INFO with -v, DEBUG with -vv."""
    if quiet:
        return logging.ERROR
    return {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)


def setup_logging(verbose: int = 0, quiet: bool = False) -> Callable[[], None]:
    """Configure the root logger for a CLI run; returns the function that undoes it."""
    level = level_for(verbose, quiet)
    root = logging.getLogger()
    before = root.level, {name: logging.getLogger(name).level for name in NOISY}
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter(FORMAT))
    handler.addFilter(RunFilter(level, person=not quiet))
    root.addHandler(handler)
    # records of person lines must be created even when the shown level is above INFO
    root.setLevel(min(level, logging.INFO))
    for noisy in NOISY:
        logging.getLogger(noisy).setLevel(logging.DEBUG if verbose > 1 else logging.WARNING)

    def undo() -> None:
        root.removeHandler(handler)
        root.setLevel(before[0])
        for name, old in before[1].items():
            logging.getLogger(name).setLevel(old)

    return undo


@contextlib.contextmanager
def quieter(name: str = "nighttrack", level: int = logging.ERROR) -> Iterator[None]:
    """Raise logger ``name`` to ``level`` inside the block (e.g. a benchmark building random-weight
    networks, whose "randomly initialised" notices would fill its table), and restore it afterwards."""
    logger = logging.getLogger(name)
    before = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(before)
