"""What the ONNX export and the ONNX Runtime backend share: the optional packages, the chain's networks,
nested outputs as flat tensor lists, the export folder's manifest and ORT sessions.

Only the networks go to ONNX; everything around them stays in Python, unchanged:

* a stage's network (``stage.net``: DCE++, CGD, DnCNN, ...): its ``forward`` on the tensor the stage
  hands it (RGB [0, 1], padded or resized by the stage's own Python code);
* the tracker's **template branch** (``net.template``: N x 3 x 127 x 127 BGR 0-255 -> the template
  features / correlation kernels, flattened into one output per tensor) and its **track branch**
  (``net.track``: the search crop N x 3 x S x S BGR 0-255 plus those features -> the heads' outputs,
  ``cls``, ``loc`` and, for SiamCAR, ``cen``).

Export: :mod:`nighttrack.onnx_export`; int8 quantization: :mod:`nighttrack.onnx_quantize`; the ORT
runtime: :mod:`nighttrack.ort_runtime`; the backend interface: :mod:`nighttrack.backends`.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .errors import InputContractError, MissingPackageError, NightTrackError

log = logging.getLogger(__name__)


#: What to run to get the optional packages (the one-line error says it).
INSTALL_HINT = "pip install 'nighttrack[onnx]'  (or: pip install onnx onnxruntime)"
#: Max abs difference ORT vs torch accepted on export (outputs larger than 1 in magnitude: relative).
TOLERANCE = 1e-4
#: Default ONNX opset: 18 is the first with antialiased Resize (CGD's condition-map shrink).
DEFAULT_OPSET = 18
#: Version of the export folder layout (in the manifest and in the cache key).
FORMAT = 1
#: Precisions an export folder can hold: the fp32 files always, the int8 ones with ``--quantize int8``.
ONNX_PRECISIONS = ("fp32", "int8")
MANIFEST = "manifest.json"


class NotExportableError(InputContractError):
    """A network (or a stage) that cannot be exported; the message is the one-line reason."""


class ParityError(NightTrackError, ArithmeticError):
    """An exported file whose ONNX Runtime outputs differ from torch's by more than :data:`TOLERANCE`."""


def require_onnx(what: str = "--backend onnxruntime") -> tuple[Any, Any]:
    """Import ``onnx`` and ``onnxruntime``; a one-line :class:`MissingPackageError` when either is missing."""
    try:
        import onnx
        import onnxruntime
    except ImportError as exc:
        missing = getattr(exc, "name", None) or "onnx/onnxruntime"
        raise MissingPackageError(
            f"{what} needs the packages onnx and onnxruntime ({missing} is not installed): {INSTALL_HINT}"
        ) from None
    return onnx, onnxruntime


# -- nested outputs <-> flat tensor lists (JSON-able trees for the manifest) ---------------------------
def flatten(obj: Any) -> tuple[list[Any], Any]:
    """Leaves (tensors or arrays) of nested lists / tuples / dicts, and the tree: a leaf is its index,
    ``{"list": [...]}``, ``{"tuple": [...]}`` or ``{"dict": [[key, subtree], ...]}``."""
    leaves: list[Any] = []

    def walk(o: Any) -> Any:
        if isinstance(o, dict):
            return {"dict": [[k, walk(v)] for k, v in o.items()]}
        if isinstance(o, (list, tuple)):
            return {type(o).__name__ if isinstance(o, tuple) else "list": [walk(v) for v in o]}
        leaves.append(o)
        return len(leaves) - 1

    return leaves, walk(obj)


def unflatten(tree: Any, leaves: list[Any]) -> Any:
    """The inverse of :func:`flatten`."""
    if isinstance(tree, int):
        return leaves[tree]
    if "dict" in tree:
        return {k: unflatten(v, leaves) for k, v in tree["dict"]}
    if "tuple" in tree:
        return tuple(unflatten(v, leaves) for v in tree["tuple"])
    return [unflatten(v, leaves) for v in tree["list"]]


def leaf_names(tree: Any, prefix: str) -> list[str]:
    """Output names from a tree: dict keys where there are any (``cls``, ``loc``), else ``prefix<i>``."""
    names: dict[int, str] = {}

    def walk(t: Any, path: str) -> None:
        if isinstance(t, int):
            names[t] = path
        elif "dict" in t:
            for k, v in t["dict"]:
                walk(v, f"{path}_{k}" if path else str(k))
        else:
            for i, v in enumerate(t.get("list", t.get("tuple", []))):
                walk(v, f"{path}_{i}" if path else f"{prefix}{i}")

    walk(tree, "")
    return [names[i] if names[i] else f"{prefix}{i}" for i in range(len(names))]


# -- what the chain's networks are ---------------------------------------------------------------------
@dataclass
class Network:
    """One exportable network of a built chain.

    Attributes:
        role: ``enhancer``, ``denoiser``, ``template`` or ``track``.
        name: stage name (``dce``, ``cgd``) or the tracker's name.
        module: the torch module whose ``method`` is exported (``stage.net`` or ``tracker.net``).
        method: ``forward``, ``template`` or ``track``.
        sampled: CGD ``latent=sample``: the latents are extra inputs.
        calls: the arguments it was called with on a real frame (one per input size), for the export
            sizes and the parity check on real inputs.
        owner: the stage or the tracker whose ``net`` it is.
    """

    role: str
    name: str
    module: nn.Module
    method: str
    sampled: bool = False
    calls: list[tuple] = field(default_factory=list)
    owner: Any = None

    @property
    def key(self) -> str:
        return f"{self.role}-{self.name}"


def stage_role(stage: Any) -> str:
    """``enhancer`` or ``denoiser``, from the package the stage class comes from."""
    return "denoiser" if ".denoisers" in type(stage).__module__ else "enhancer"


def stage_reason(stage: Any) -> str | None:
    """Why ``stage`` cannot be exported (one line), or ``None`` when its network can be."""
    name = getattr(stage, "name", type(stage).__name__)
    what = f"{stage_role(stage)} {name}"
    net = getattr(stage, "net", None)
    if not isinstance(net, nn.Module) or not any(True for _ in net.parameters()):
        return f"{what}: no network to export (a classical image operation); it runs in Python as it is"
    if getattr(net, "latent_mode", None) == "ensemble":
        return (
            f"{what}: latent=ensemble:{net.ensemble} averages several sampled runs inside the network; "
            "export latent=mean (deterministic) or latent=sample (latents as inputs)"
        )
    mode = getattr(stage, "compile", "none")  # CGD's option (nn.Module.compile is a method)
    if isinstance(mode, str) and mode != "none":
        return f"{what}: compile={mode} replaces the network's forward; use compile=none"
    if net.training:
        return (
            f"{what}: its network runs in train mode (official mode: batch statistics, random "
            "DropPath), which an inference graph cannot reproduce; drop official=true"
        )
    return None


def _unique(items: Iterable[Any]) -> list[Any]:
    seen: set[int] = set()
    out = []
    for item in items:
        if id(item) not in seen:
            seen.add(id(item))
            out.append(item)
    return out


def chain_stages(tracker: Any) -> list[Any]:
    """The distinct stage modules of the tracker's chain (template and search lists)."""
    chain = getattr(tracker, "preprocess", None)
    if chain is None:
        return []
    return _unique(list(chain.template_stages) + list(chain.search_stages))


def networks_of(tracker: Any) -> tuple[list[Network], list[dict[str, str]]]:
    """The exportable networks of a built tracker and ``[{role, name, reason}]`` for what is not."""
    nets: list[Network] = []
    skipped: list[dict[str, str]] = []
    for stage in chain_stages(tracker):
        name = getattr(stage, "name", type(stage).__name__)
        reason = stage_reason(stage)
        if reason is not None:
            skipped.append({"role": stage_role(stage), "name": name, "reason": reason})
            continue
        sampled = getattr(stage.net, "latent_mode", None) == "sample"
        nets.append(Network(stage_role(stage), name, stage.net, "forward", sampled=sampled, owner=stage))
    net = getattr(tracker, "net", None)
    tname = getattr(tracker, "name", type(tracker).__name__)
    if isinstance(net, nn.Module) and hasattr(net, "template") and hasattr(net, "track"):
        nets.append(Network("template", tname, net, "template", owner=tracker))
        nets.append(Network("track", tname, net, "track", owner=tracker))
    else:
        skipped.append(
            {
                "role": "tracker",
                "name": tname,
                "reason": f"tracker {tname}: no network to export (it runs in Python as it is)",
            }
        )
    return nets, skipped


# -- recording the calls a chain makes --------------------------------------------------------------------
def clone_call(obj: Any) -> Any:
    """A copy of nested tensors as normal tensors (the tracker runs in inference mode; the exporter's
    tracer cannot take inference tensors)."""
    leaves, tree = flatten(obj)
    with torch.inference_mode(False):
        copies = [x.detach().clone() if isinstance(x, torch.Tensor) else x for x in leaves]
    return unflatten(tree, copies)


@contextmanager
def recording(nets: list[Network], record: Callable[[Network, tuple], None]) -> Iterator[None]:
    """While in the block, every call of each network's method also calls ``record(net, args)`` first
    (``args`` as given: :func:`clone_call` copies them into normal tensors to keep). The methods and every
    random state are restored on exit."""
    originals: list[tuple[Network, Callable]] = []
    for n in nets:
        fn = getattr(n.module, n.method)
        originals.append((n, fn))

        def wrapper(*args, _n=n, _fn=fn, **kwargs):
            record(_n, args)
            return _fn(*args, **kwargs)

        object.__setattr__(n.module, n.method, wrapper)  # temporary: removed in the finally below
    generators = [
        (g, g.get_state())
        for n in nets
        if isinstance(g := getattr(n.module, "generator", None), torch.Generator)
    ]
    try:
        with torch.random.fork_rng(devices=[]):
            yield
    finally:
        for n, _fn in originals:
            if n.method in n.module.__dict__:
                del n.module.__dict__[n.method]
        for g, state in generators:
            g.set_state(state)


def example_inputs(net: Network, call: tuple) -> tuple[list[torch.Tensor], Any, list[str]]:
    """Flat input tensors, the input tree and the input names for one recorded call."""
    if net.method == "forward":
        x = call[0]
        flat = [x.float()]
        names = ["image"]
        if net.sampled:
            zx, zk = net.module.sample_latents(x.shape[0], x.shape[2], x.shape[3], x.device)
            flat.append(zx)
            names.append("z_x")
            if zk is not None:
                flat.append(zk)
                names.append("z_k")
        return flat, None, names
    leaves, tree = flatten(call)
    flat = [t.float() for t in leaves]
    if net.method == "template":
        return flat, tree, ["template"]
    return flat, tree, ["search"] + [f"kernel{i}" for i in range(len(flat) - 1)]


# -- sessions, the manifest ------------------------------------------------------------------------------
def session(path: Path, threads: int | None = None, device: str = "cpu"):
    _, ort = require_onnx()
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = max(1, int(threads or torch.get_num_threads()))
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3  # warnings about unused initialisers are not the user's concern
    providers = ["CPUExecutionProvider"]
    if torch.device(device).type == "cuda" and "CUDAExecutionProvider" in ort.get_available_providers():
        providers.insert(0, "CUDAExecutionProvider")
    return ort.InferenceSession(str(path), sess_options=opts, providers=providers)


def to_numpy(t: torch.Tensor) -> np.ndarray:
    return np.ascontiguousarray(t.detach().float().cpu().numpy())


def chain_record(spec: Any) -> dict[str, Any]:
    """The chain fields an export depends on (not the backend, the folder or the precision: fp32)."""
    from dataclasses import asdict

    return {k: v for k, v in asdict(spec).items() if k not in ("backend", "onnx_dir", "precision")}


def read_manifest(folder: str | os.PathLike) -> dict[str, Any]:
    """The ``manifest.json`` of an export folder (one-line errors for a missing or unreadable one)."""
    from .errors import DataFormatError, MissingDataError

    path = Path(folder) / MANIFEST
    if not path.is_file():
        raise MissingDataError(
            f"{path}: not an export folder (no {MANIFEST}); make one with nighttrack export"
        )
    from .io import read_input_text

    text = read_input_text(path, "export manifest")
    try:
        manifest = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise DataFormatError(f"{path}: not valid JSON ({exc}); export again") from None
    if manifest.get("format") != FORMAT:
        raise DataFormatError(
            f"{path}: export format {manifest.get('format')!r}, expected {FORMAT}; export again"
        )
    return manifest


def once() -> dict:
    from .logs import ONCE

    return ONCE
