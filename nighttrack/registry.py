"""Name -> builder tables, one per kind of plug-in (timm-style, without import side effects).

Each plug-in package fills its own :class:`Registry` with *lazy* entries (``"module:function"``
strings), so listing names imports nothing and building one imports only its family.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .errors import UnknownNameError


@dataclass
class Entry:
    """One registered name: a builder (callable or ``"pkg.module:attr"``) and a one-line description."""

    name: str
    target: Callable[..., Any] | str
    help: str = ""
    aliases: tuple[str, ...] = field(default_factory=tuple)

    def resolve(self) -> Callable[..., Any]:
        if callable(self.target):
            return self.target
        module, _, attr = self.target.partition(":")
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj


class Registry:
    """A table of builders for one kind (``"enhancer"``, ``"denoiser"``, ``"tracker"``, ...).

    Example:
        >>> ENHANCERS = Registry("enhancer")
        >>> ENHANCERS.add("none", "nighttrack.stage:Identity", help="no enhancement")
        >>> ENHANCERS.names()
        ['none']
    """

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._aliases: dict[str, str] = {}

    def add(
        self, name: str, target: Callable[..., Any] | str, help: str = "", aliases: tuple[str, ...] = ()
    ) -> None:
        """Register ``name``; a second registration of the same name is a programming error."""
        if name in self._entries or name in self._aliases:
            raise ValueError(f"{self.kind} '{name}' is registered twice")
        self._entries[name] = Entry(name, target, help, tuple(aliases))
        for alias in aliases:
            self._aliases[alias] = name

    def register(self, name: str, help: str = "", aliases: tuple[str, ...] = ()):
        """Decorator form of :meth:`add`."""

        def wrap(fn):
            self.add(name, fn, help, aliases)
            return fn

        return wrap

    def canonical(self, name: str) -> str:
        """The registered name for ``name`` or one of its aliases; raises :class:`UnknownNameError`."""
        key = str(name).strip().lower()
        if key in self._entries:
            return key
        if key in self._aliases:
            return self._aliases[key]
        raise UnknownNameError(self.kind, name, self._entries)

    def get(self, name: str) -> Callable[..., Any]:
        """The builder registered under ``name`` (imports its module on first use)."""
        return self._entries[self.canonical(name)].resolve()

    def build(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Call the builder of ``name`` with the given arguments."""
        return self.get(name)(*args, **kwargs)

    def names(self) -> list[str]:
        """Registered names, sorted (aliases excluded)."""
        return sorted(self._entries)

    def describe(self) -> dict[str, str]:
        """Name -> one-line help, for ``--help`` texts and error messages."""
        return {n: self._entries[n].help for n in self.names()}

    def __contains__(self, name: object) -> bool:
        try:
            self.canonical(str(name))
        except UnknownNameError:
            return False
        return True
