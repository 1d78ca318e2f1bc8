"""One family of errors. Each message says what was expected, what came, and what to do.

Every class also derives from the matching builtin, so ``except ValueError`` still catches a bad input.
The CLI turns any :class:`NightTrackError` into a one-line message and exit code 2, never a traceback.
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


class DataFormatError(NightTrackError, ValueError):
    """A data file (annotation, results, attributes, index) that does not parse; names file and line."""


class MissingDataError(NightTrackError, FileNotFoundError):
    """A file or folder a benchmark or dataset needs that is not there; names the path."""


class ConfigError(NightTrackError, ValueError):
    """A preset or configuration file with an unknown key or a value of the wrong type."""
