"""Weights as data, and strict loading of any official checkpoint container.

* :class:`WeightsSpec` records where a checkpoint comes from (file name, source URL, sha256, licence,
  container) so that a missing file gets an error saying where to get it and where to put it.
* :func:`resolve_weights` turns ``weights=`` (a path, a registered name, or ``None`` for the bundled
  default) into a file. Nothing is ever downloaded as a side effect; :func:`fetch_weights` is the one
  explicit download, with a timeout and a sha256 check.
* :func:`load_state_dict_file` reads ``.pth``/``.pt`` with ``torch.load(weights_only=True)`` or
  ``.safetensors``; :func:`unwrap_state_dict` strips containers (``state_dict``, ``params``, ``model``)
  and wrapper prefixes (``module.``, ``_orig_mod.``); :func:`load_strict` loads with ``strict=True``
  after checking keys *and* shapes, and raises :class:`CheckpointMismatchError` naming the missing,
  unexpected and mis-shaped keys.
* :func:`load_weights` is the one loader of every plug-in family: ``weights=`` resolved against the
  family's table entry (:class:`nighttrack.registry.Entry`: registered weights, default weights), read,
  unwrapped, passed through the family's checkpoint filter hook, loaded strictly.
"""

from __future__ import annotations

import hashlib
import logging
import os
import urllib.request
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import CheckpointError, CheckpointMismatchError, MissingWeightsError, UnknownNameError
from .logs import ONCE

if TYPE_CHECKING:  # torch is imported where it is used: the family tables (WeightsSpec) stay light
    import torch

    from .registry import Entry

log = logging.getLogger(__name__)

#: Container keys that official code wraps a state_dict in, tried in this order.
CONTAINER_KEYS = ("state_dict", "params", "params_ema", "model", "net", "network")
#: Prefixes added by DataParallel/DDP and torch.compile.
WRAPPER_PREFIXES = ("module.", "_orig_mod.")
#: ``weights=RANDOM`` asks for the random initialisation even where default weights exist.
RANDOM = "random"
#: Every spelling of :data:`RANDOM` (``scratch``: the CGD trainer's word for it).
RANDOM_NAMES = (RANDOM, "scratch")


def is_random(weights: object) -> bool:
    """True when ``weights`` asks for a random initialisation (:data:`RANDOM_NAMES`)."""
    return isinstance(weights, str) and weights in RANDOM_NAMES


@dataclass(frozen=True)
class WeightsSpec:
    """Where one checkpoint comes from and how to read it.

    Attributes:
        name: registered name, e.g. ``"dce/official"``.
        file: file name in the cache directory (``$NIGHTTRACK_HOME/weights/``).
        url: where a user gets it (an official release page or direct link); ``""`` for bundled files.
        sha256: hex digest of the file; ``""`` when unknown (then no check is possible).
        license: licence of the weights, e.g. ``"CC BY-NC 4.0"``.
        bundled: path of a file shipped inside the package, relative to the ``nighttrack`` package folder
            of the plug-in that registers it (``package``), or ``""``.
        package: the package holding ``bundled`` (e.g. ``"nighttrack.enhancers"``).
        notes: anything a user must know (origin commit, what it was trained on, its container).
        architecture: what the weights were trained as, for families that read it before building the
            network (CGD: ``{"config": "small", "mkcr": True, "nrtc": False}``); empty otherwise.

    The container a file comes in (bare, ``{'params': ...}``, a pysot snapshot) is recognised by
    :func:`unwrap_state_dict` whatever it is, so it is not recorded here.
    """

    name: str
    file: str
    url: str = ""
    sha256: str = ""
    license: str = ""
    bundled: str = ""
    package: str = ""
    notes: str = ""
    architecture: Mapping[str, Any] = field(default_factory=dict, hash=False)


def nighttrack_home() -> Path:
    """The cache directory: ``$NIGHTTRACK_HOME``, default ``~/.cache/nighttrack``."""
    return Path(os.environ.get("NIGHTTRACK_HOME", Path.home() / ".cache" / "nighttrack")).expanduser()


def weights_dir() -> Path:
    """Where registered checkpoints are looked for: ``<nighttrack_home>/weights``."""
    return nighttrack_home() / "weights"


def sha256_file(path: str | os.PathLike) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _bundled_path(spec: WeightsSpec) -> Path | None:
    if not spec.bundled:
        return None
    import importlib

    pkg = importlib.import_module(spec.package or "nighttrack")
    path = Path(next(iter(pkg.__path__))) / spec.bundled
    return path if path.is_file() else None


def resolve_weights(
    weights: str | os.PathLike | None,
    table: Mapping[str, WeightsSpec],
    kind: str,
    default: str | None = None,
) -> Path | None:
    """Turn a ``weights=`` argument into an existing file.

    Args:
        weights: a path to a file, a name registered in ``table``, or ``None`` for ``default``.
        table: registered :class:`WeightsSpec` by name, for this family.
        kind: what is being loaded, for messages (e.g. ``"enhancer dce"``).
        default: registered name used when ``weights`` is ``None``; ``None`` means random init.

    Returns:
        The file to read, or ``None`` when no weights were asked for and there is no default.

    Raises:
        MissingWeightsError: a path that does not exist, or a registered file not in the cache; the
            message gives the URL and the exact place to put the file.
        UnknownNameError: a name that is neither a file nor registered.
    """
    if weights is None:
        if default is None:
            return None
        weights = default
    text = os.fspath(weights)
    path = Path(text).expanduser()
    if path.is_file():
        return path
    if path.exists():  # a folder named x.pth, a FIFO, a device: say what it is
        from .io import MAX_CHECKPOINT_BYTES, check_input_file  # numpy: not imported to list the tables

        check_input_file(path, f"{kind} weights file", MAX_CHECKPOINT_BYTES)
    if text in table:
        spec = table[text]
        bundled = _bundled_path(spec)
        if bundled is not None:
            return bundled
        cached = weights_dir() / spec.file
        if cached.is_file():
            if spec.sha256 and sha256_file(cached) != spec.sha256:
                raise CheckpointError(
                    f"{cached}: sha256 differs from the registered {spec.sha256[:12]}...; "
                    f"delete it and get '{spec.name}' again from {spec.url or 'its source'}"
                )
            return cached
        where = f" from {spec.url}" if spec.url else ""
        raise MissingWeightsError(
            f"{kind} weights '{spec.name}' are not on this machine: get {spec.file}{where} "
            f"(licence: {spec.license or 'see source'}) and put it at {cached} "
            f"(or pass the file's path as weights)"
        )
    if any(sep in text for sep in ("/", "\\")) or path.suffix:
        raise MissingWeightsError(f"{kind} weights file not found: {text}")
    raise UnknownNameError(f"{kind} weights", text, table)


def fetch_weights(spec: WeightsSpec, timeout: float = 20.0) -> Path:
    """Explicitly download ``spec`` into the cache, verifying its sha256; never called implicitly.

    Raises:
        MissingWeightsError: no URL, no network (within ``timeout`` seconds), or a sha256 mismatch.
    """
    if not spec.url or not spec.sha256:
        raise MissingWeightsError(f"'{spec.name}' has no verified download; get it by hand from {spec.url}")
    target = weights_dir() / spec.file
    try:
        with urllib.request.urlopen(spec.url, timeout=timeout) as response:  # noqa: S310 (https URL of data)
            data = response.read()
    except OSError as exc:
        raise MissingWeightsError(
            f"could not download {spec.url} ({exc}); place the file at {target}"
        ) from exc
    digest = hashlib.sha256(data).hexdigest()
    if digest != spec.sha256:
        raise MissingWeightsError(
            f"{spec.url}: sha256 {digest[:12]}... is not the registered {spec.sha256[:12]}..."
        )
    from .io import atomic_write_bytes  # numpy: not imported to list the family tables

    atomic_write_bytes(target, data)
    return target


def load_state_dict_file(path: str | os.PathLike) -> Any:
    """Read a checkpoint file without running code: safetensors, or ``torch.load(weights_only=True)``.

    Returns the raw object (a state_dict or a container of one), on the CPU.
    """
    import torch

    path = Path(path)
    if not path.exists():
        raise MissingWeightsError(f"checkpoint not found: {path}")
    from .io import MAX_CHECKPOINT_BYTES, check_input_file

    check_input_file(path, "checkpoint", MAX_CHECKPOINT_BYTES)  # a FIFO, a device, a folder: refused
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            return load_file(str(path), device="cpu")
        return torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError as exc:
        raise MissingWeightsError(f"checkpoint not found: {path}") from exc
    except Exception as exc:  # unpickling refused, truncated file, not a checkpoint at all
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"{path}: not a readable checkpoint ({first})") from exc


def unwrap_state_dict(obj: Any, source: str = "checkpoint") -> dict[str, torch.Tensor]:
    """Return the flat ``{key: tensor}`` inside any official container, wrapper prefixes removed.

    Handles a bare state_dict, ``{'params': ...}`` (BasicSR / CGDenoiser), ``{'state_dict': ...}`` and
    ``{'epoch', 'state_dict', 'optimizer'}`` (pysot snapshots), ``{'model': ...}``, and ``module.`` /
    ``_orig_mod.`` prefixes (DataParallel, DDP, torch.compile).
    """
    while isinstance(obj, Mapping) and not _is_state_dict(obj):
        for key in CONTAINER_KEYS:
            if key in obj and isinstance(obj[key], Mapping):
                obj = obj[key]
                break
        else:
            raise CheckpointError(
                f"{source}: no state_dict found; top-level keys are {sorted(map(str, obj))[:8]} "
                f"(expected tensors or one of {', '.join(CONTAINER_KEYS)})"
            )
    if not isinstance(obj, Mapping):
        raise CheckpointError(
            f"{source}: expected a state_dict (a mapping of tensors), got {type(obj).__name__}"
        )
    return clean_state_dict(obj)


def _is_state_dict(obj: Mapping) -> bool:
    import torch

    return len(obj) > 0 and all(isinstance(v, torch.Tensor) for v in obj.values())


def clean_state_dict(state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Strip ``module.`` / ``_orig_mod.`` from keys where *every* key has the prefix."""
    out = dict(state)
    changed = True
    while changed:
        changed = False
        for prefix in WRAPPER_PREFIXES:
            if out and all(k.startswith(prefix) for k in out):
                out = {k[len(prefix) :]: v for k, v in out.items()}
                changed = True
    return out


def compare_state_dict(
    module: torch.nn.Module, state: Mapping[str, torch.Tensor]
) -> tuple[list[str], list[str], list[str]]:
    """Missing, unexpected and mis-shaped keys of ``state`` against ``module.state_dict()``."""
    own = module.state_dict()
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    misshaped = [
        f"{k} {tuple(state[k].shape)} vs {tuple(own[k].shape)}"
        for k in own
        if k in state and tuple(state[k].shape) != tuple(own[k].shape)
    ]
    return missing, unexpected, misshaped


def _summarise(keys: Iterable[str], most: int = 6) -> str:
    keys = list(keys)
    text = ", ".join(keys[:most])
    return text + (f" (+{len(keys) - most} more)" if len(keys) > most else "")


def load_strict(
    module: torch.nn.Module,
    state: Mapping[str, torch.Tensor],
    source: str = "checkpoint",
    drop: Iterable[str] = (),
    hint: str = "",
) -> None:
    """Load ``state`` into ``module`` with ``strict=True`` after a readable key/shape check.

    Args:
        module: the network; its ``state_dict()`` keys are the official ones.
        state: a flat state_dict (see :func:`unwrap_state_dict`).
        source: the file name, for messages.
        drop: key prefixes to remove first, each a deliberate, logged choice (e.g. ``"pe."`` for the
            training-only posterior estimator of an inference-only CGDenoiser).
        hint: appended to a mismatch message, e.g. which configuration the checkpoint looks like.

    Raises:
        CheckpointMismatchError: naming missing, unexpected and mis-shaped keys.
    """
    state = dict(state)
    for prefix in drop:
        dropped = [k for k in state if k.startswith(prefix)]
        if dropped:
            log.info("%s: dropping %d '%s*' keys by choice", source, len(dropped), prefix)
            for k in dropped:
                del state[k]
    missing, unexpected, misshaped = compare_state_dict(module, state)
    if missing or unexpected or misshaped:
        parts = []
        if missing:
            parts.append(f"missing {len(missing)}: {_summarise(missing)}")
        if unexpected:
            parts.append(f"unexpected {len(unexpected)}: {_summarise(unexpected)}")
        if misshaped:
            parts.append(f"mis-shaped {len(misshaped)}: {_summarise(misshaped, 4)}")
        tail = f"; {hint}" if hint else ""
        raise CheckpointMismatchError(
            f"{source} does not match {type(module).__name__}: " + "; ".join(parts) + tail
        )
    module.load_state_dict(state, strict=True)


def resolve_family_weights(
    weights: str | os.PathLike | None, family: Entry, variant: str | None = None
) -> Path | None:
    """The file ``weights=`` means for a plug-in family, or ``None`` for a random initialisation.

    ``weights`` is a path, a name registered in ``family.weights``, :data:`RANDOM`, or ``None`` for the
    family's default (of ``variant`` where it depends on it). No default, :data:`RANDOM`, and a bundled
    default missing from this build (logged) give ``None``; an explicit ``weights`` that is missing raises.

    Raises:
        MissingWeightsError / UnknownNameError: see :func:`resolve_weights`.
    """
    kind = family.label
    if is_random(weights):
        log.info("%s: random initialisation (weights=%r)", kind, weights)
        return None
    default = family.default_for(variant) if weights is None else None
    table = family.weights_table()
    if weights is None and default is not None:
        spec = table[default]
        if spec.bundled and _bundled_path(spec) is None:
            log.warning(
                "%s: bundled weights %s are not in this build; random init", kind, spec.bundled, extra=ONCE
            )
            return None
    path = resolve_weights(weights, table, kind, default)
    if path is None:
        log.warning("%s: no weights given; the network is randomly initialised", kind, extra=ONCE)
    return path


def check_finite_state(state: Mapping[str, torch.Tensor], source: str = "checkpoint") -> None:
    """Refuse a state_dict with NaN or infinite values: a network built from it scores nonsense that looks
    plausible (a frozen box), so the error names the file, the first bad key and how many there are.

    Raises:
        CheckpointError: naming ``source`` and the first floating tensor that is not finite.
    """
    import torch

    bad = [
        k
        for k, v in state.items()
        if isinstance(v, torch.Tensor) and v.is_floating_point() and not bool(torch.isfinite(v).all())
    ]
    if bad:
        v = state[bad[0]].float()
        what = "NaN" if bool(torch.isnan(v).any()) else "infinite"
        more = f" (and {len(bad) - 1} more tensors)" if len(bad) > 1 else ""
        raise CheckpointError(
            f"{source}: {what} values in '{bad[0]}'{more}; the checkpoint is corrupt or from a diverged "
            "training: use another one"
        )


def read_state_dict(path: str | os.PathLike) -> dict[str, torch.Tensor]:
    """The flat state_dict of a checkpoint file, whatever its container (:func:`unwrap_state_dict`),
    checked to hold only finite values (:func:`check_finite_state`)."""
    state = unwrap_state_dict(load_state_dict_file(path), source=str(path))
    check_finite_state(state, str(path))
    return state


def load_state(
    net: torch.nn.Module, state: Mapping[str, torch.Tensor], family: Entry, source: str, hint: str = ""
) -> None:
    """Run the family's checkpoint filter on ``state`` (if it has one), then :func:`load_strict`."""
    if family.filter is not None:
        from .registry import resolve

        state = resolve(family.filter)(dict(state), net, source)
    load_strict(net, state, source=source, hint=hint or f"expected a {family.label} checkpoint")


def load_weights(
    net: torch.nn.Module,
    weights: str | os.PathLike | None,
    family: Entry,
    variant: str | None = None,
) -> Path | None:
    """The one loader of every plug-in family: resolve, read, unwrap, filter and strictly load.

    Args:
        net: the network, with the official state_dict keys.
        weights: a path, a registered name of ``family``, :data:`RANDOM`, or ``None`` for the default.
        family: the plug-in's family table entry (registered weights, default, filter hook).
        variant: for families whose default weights depend on the variant (trackers, CGD).

    Returns:
        The file loaded, or ``None`` (random initialisation, logged).

    Raises:
        MissingWeightsError, UnknownNameError, CheckpointError, CheckpointMismatchError.
    """
    path = resolve_family_weights(weights, family, variant)
    if path is None:
        return None
    load_state(net, read_state_dict(path), family, str(path))
    log.info("%s: loaded %s", family.label, path, extra=ONCE)
    return path


def fill_batchnorm_counters(
    state: dict[str, torch.Tensor], net: torch.nn.Module, source: str
) -> dict[str, torch.Tensor]:
    """Checkpoint filter: BatchNorm ``num_batches_tracked`` counters the file lacks (pysot files do; they
    are not used at inference) are set to 0, logged."""
    import torch

    own = net.state_dict()
    filled = [k for k in own if k.endswith("num_batches_tracked") and k not in state]
    if filled:
        log.info(
            "%s: %d BatchNorm num_batches_tracked counters not in the file; set to 0", source, len(filled)
        )
        for k in filled:
            state[k] = torch.zeros_like(own[k])
    return state


def save_state_dict(
    module_or_state: torch.nn.Module | Mapping[str, torch.Tensor], path: str | os.PathLike, half: bool = False
) -> Path:
    """Write a plain state_dict atomically: ``.safetensors`` by suffix, else a ``torch.save`` file.

    ``half=True`` stores floating tensors as fp16 (bundled weights are kept small this way).
    """
    import torch

    from .io import atomic_write_bytes

    state = module_or_state.state_dict() if isinstance(module_or_state, torch.nn.Module) else module_or_state
    state = {
        k: (v.half() if half and v.is_floating_point() else v).detach().cpu().contiguous()
        for k, v in state.items()
    }
    path = Path(path)
    if path.suffix == ".safetensors":
        from safetensors.torch import save

        atomic_write_bytes(path, save(state))
    else:
        import io

        buf = io.BytesIO()
        torch.save(state, buf)
        atomic_write_bytes(path, buf.getvalue())
    return path
