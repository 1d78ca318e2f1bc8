"""Family tables, one per kind of plug-in (timm's pretrained configs, without import side effects).

Each plug-in kind keeps one table in a file of the same name, ``family.py`` (``trackers/family.py``,
``enhancers/family.py``, ``nighttrack/denoisers/family.py``). The table is a :class:`Registry` of
:class:`Entry` rows; each row holds, as data, everything the kernel needs to know about one plug-in:
its builder, its options / params dataclass, its preset file, its registered weights, its default
weights and its checkpoint filter. Builders and classes are *lazy* (``"module:attr"`` strings), so
listing names imports nothing of a family and building one imports only that family.

See ``docs/extending.md`` for adding a plug-in.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import UnknownNameError

Lazy = Callable[..., Any] | type | str


def resolve(target: Lazy) -> Any:
    """The object a lazy reference names: itself, or ``"pkg.module:attr.sub"`` imported on first use."""
    if not isinstance(target, str):
        return target
    module, _, attr = target.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True)
class Entry:
    """One row of a family table.

    Attributes:
        name: the registered name (lower case), e.g. ``"dce"``.
        target: the builder (callable or ``"pkg.module:attr"``).
        help: one line for ``--help`` texts and error messages.
        aliases: other names that resolve to this one.
        kind: the table's kind (``"tracker"``, ``"enhancer"``, ``"denoiser"``); set by the registry.
        options: the options / params dataclass (lazy); its defaults are the plug-in's defaults.
        presets: the preset file, relative to ``package`` (e.g. ``"presets/siamrpnpp.yaml"``); ``""``:
            none (the dataclass defaults are the only preset).
        package: the plug-in package that holds ``presets`` and bundled weights.
        weights: the registered checkpoints of this plug-in (:class:`~nighttrack.weights.WeightsSpec`).
        default_weights: the registered name used when ``weights=None``; a mapping variant -> name for
            families whose default depends on the variant; ``None``: random initialisation.
        filter: the checkpoint filter hook (lazy), ``filter(state, net, source) -> state``: run between
            unwrapping and the strict load, for a family's named, logged relaxations (trackers fill
            ``num_batches_tracked``, CGD drops the training-only ``pe.*`` keys).
        kwargs: fixed keyword arguments of this row's builder (timm's entrypoint arguments), e.g. the
            stage class of a learned enhancer or the ablation variant of ``cgd-mkcr``.

    A kind's build function (``build_enhancer``, ``build_denoiser``, ``build_tracker``) calls the
    builder as ``builder(entry, weights, **entry.kwargs, **options)``: a builder gets its own row.
    """

    name: str
    target: Lazy
    help: str = ""
    aliases: tuple[str, ...] = ()
    kind: str = ""
    options: Lazy | None = None
    presets: str = ""
    package: str = ""
    weights: tuple[Any, ...] = ()  # WeightsSpec rows (not imported: nighttrack.weights imports this module)
    default_weights: str | Mapping[str, str] | None = None
    filter: Lazy | None = None
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def resolve(self) -> Callable[..., Any]:
        """The builder (imports its module on first use)."""
        return resolve(self.target)

    @property
    def label(self) -> str:
        """``"<kind> <name>"``, as messages name the plug-in (e.g. ``"enhancer dce"``)."""
        return f"{self.kind} {self.name}".strip()

    def options_class(self) -> type | None:
        """The options / params dataclass, imported."""
        return None if self.options is None else resolve(self.options)

    def weights_table(self) -> dict[str, Any]:
        """Registered name -> :class:`~nighttrack.weights.WeightsSpec` of this entry."""
        return {spec.name: spec for spec in self.weights}

    def default_for(self, variant: str | None = None) -> str | None:
        """The default registered weights (of ``variant`` where they depend on it)."""
        if isinstance(self.default_weights, Mapping):
            return self.default_weights.get(variant) if variant is not None else None
        return self.default_weights

    def preset_path(self):
        """The preset file as a path (``None`` without one)."""
        if not self.presets:
            return None
        from pathlib import Path

        pkg = importlib.import_module(self.package)
        return Path(next(iter(pkg.__path__))) / self.presets


class Registry:
    """A table of builders for one kind (``"enhancer"``, ``"denoiser"``, ``"tracker"``, ...).

    Example:
        >>> ENHANCERS = Registry("enhancer")
        >>> ENHANCERS.add("none", "nighttrack.stage:Identity", help="no enhancement")
        >>> ENHANCERS.names()
        ['none']
    """

    def __init__(self, kind: str, entry_type: type[Entry] = Entry):
        self.kind = kind
        self.entry_type = entry_type
        self._entries: dict[str, Entry] = {}
        self._aliases: dict[str, str] = {}

    def add(
        self,
        name: str,
        target: Lazy,
        help: str = "",
        aliases: tuple[str, ...] = (),
        **fields: Any,
    ) -> None:
        """Register ``name`` with the other :class:`Entry` fields (``options``, ``weights``, ...).

        A second registration of the same name is a programming error.
        """
        if name in self._entries or name in self._aliases:
            raise ValueError(f"{self.kind} '{name}' is registered twice")
        self._entries[name] = self.entry_type(name, target, help, tuple(aliases), kind=self.kind, **fields)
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

    def entry(self, name: str) -> Entry:
        """The table row of ``name`` or one of its aliases; raises :class:`UnknownNameError`."""
        return self._entries[self.canonical(name)]

    def entries(self) -> list[Entry]:
        """Every row, sorted by name."""
        return [self._entries[n] for n in self.names()]

    def weights(self) -> dict[str, Any]:
        """Every registered checkpoint of this kind: name -> spec (over all rows)."""
        return {spec.name: spec for entry in self.entries() for spec in entry.weights}

    def get(self, name: str) -> Callable[..., Any]:
        """The builder registered under ``name`` (imports its module on first use)."""
        return self.entry(name).resolve()

    def build_with_entry(self, name: str, *args: Any, **options: Any) -> Any:
        """Call the builder of ``name`` with its row first: ``builder(entry, *args, **kwargs, **options)``."""
        entry = self.entry(name)
        return entry.resolve()(entry, *args, **{**entry.kwargs, **options})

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
