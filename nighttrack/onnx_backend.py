"""ONNX export of a chain's networks, and ONNX Runtime as a backend behind the torch interfaces.

The one home for ONNX: export, the parity check, the export cache and the ORT sessions. Only the
networks go to ONNX; everything around them stays in Python, unchanged:

* a stage's network (``stage.net``: DCE++, CGD, DnCNN, ...): its ``forward`` on the tensor the stage
  hands it (RGB [0, 1], padded or resized by the stage's own Python code);
* the tracker's **template branch** (``net.template``: N x 3 x 127 x 127 BGR 0-255 -> the template
  features / correlation kernels, flattened into one output per tensor) and its **track branch**
  (``net.track``: the search crop N x 3 x S x S BGR 0-255 plus those features -> the heads' outputs,
  ``cls``, ``loc`` and, for SiamCAR, ``cen``).

The ORT backend builds the torch tracker as usual (its maths, crop and stage code are what run), then
replaces those methods on the module instances with calls into ORT sessions. So the tracker, the
:class:`~nighttrack.chain.StageChain` and the runner see the same interfaces, and the state_dicts (and
so the manifests' digests) are those of the weights the files were exported from.

CGDenoiser: with ``latent=mean`` the zero latent is folded into the graph (deterministic); with
``latent=sample`` the latents ``z_x`` (and ``z_k`` with MKCR) are extra inputs, drawn in Python by the
network's own ``sample_latents`` (same generator, same order as torch). ``latent=ensemble:K`` is not
exported (one-line reason); such a stage, and every stage without a network (gamma, CLAHE, NLM,
bilateral), keeps running in Python.

Files: ``<role>-<name>[_<H>x<W>].onnx`` (static files carry the input size; ``dynamic=True`` gives one
file per network with free H and W where the network allows it) and ``manifest.json`` (inputs, outputs,
shapes, dtypes, the weights' sha256, the crop sizes, the measured max abs differences).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .errors import InputContractError, MissingPackageError, NightTrackError
from .manifest import state_digest
from .paths import shorten

log = logging.getLogger(__name__)

#: What to run to get the optional packages (the one-line error says it).
INSTALL_HINT = "pip install 'nighttrack[onnx]'  (or: pip install onnx onnxruntime)"
#: Max abs difference ORT vs torch accepted on export (outputs larger than 1 in magnitude: relative).
TOLERANCE = 1e-4
#: Default ONNX opset: 18 is the first with antialiased Resize (CGD's condition-map shrink).
DEFAULT_OPSET = 18
#: Version of the export folder layout (in the manifest and in the cache key).
FORMAT = 1
MANIFEST = "manifest.json"
BACKENDS = ("torch", "onnxruntime")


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


def check_backend(backend: str) -> None:
    """:class:`InputContractError` for an unknown backend name; the missing-package error for ORT."""
    if backend not in BACKENDS:
        raise InputContractError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "onnxruntime":
        require_onnx()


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


def _leaf_names(tree: Any, prefix: str) -> list[str]:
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
    """

    role: str
    name: str
    module: nn.Module
    method: str
    sampled: bool = False
    calls: list[tuple] = field(default_factory=list)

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
        nets.append(Network(stage_role(stage), name, stage.net, "forward", sampled=sampled))
    net = getattr(tracker, "net", None)
    tname = getattr(tracker, "name", type(tracker).__name__)
    if isinstance(net, nn.Module) and hasattr(net, "template") and hasattr(net, "track"):
        nets.append(Network("template", tname, net, "template"))
        nets.append(Network("track", tname, net, "track"))
    else:
        skipped.append(
            {
                "role": "tracker",
                "name": tname,
                "reason": f"tracker {tname}: no network to export (it runs in Python as it is)",
            }
        )
    return nets, skipped


# -- a real frame and the calls it makes -----------------------------------------------------------------
def real_frame() -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """A night-like real photograph (scikit-image's astronaut, darkened, with sensor-like noise): 512 x 512
    x 3 uint8 BGR, and a box on the face (x, y, w, h px)."""
    rng = np.random.default_rng(0)
    try:
        import skimage.data

        rgb = skimage.data.astronaut().astype(np.float64) / 255.0
    except Exception:  # noqa: BLE001 - no photograph: a smooth random scene still exercises the graphs
        rgb = np.clip(rng.normal(0.5, 0.2, (512, 512, 3)), 0, 1)
    dark = 0.12 * rgb**2.2 + rng.normal(0.0, 0.01, rgb.shape)
    bgr = np.clip(dark[..., ::-1] * 255.0, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(bgr), (180.0, 60.0, 110.0, 130.0)


def _clone(obj: Any) -> Any:
    """A copy of nested tensors as normal tensors (the tracker runs in inference mode; the exporter's
    tracer cannot take inference tensors)."""
    leaves, tree = flatten(obj)
    with torch.inference_mode(False):
        copies = [x.detach().clone() if isinstance(x, torch.Tensor) else x for x in leaves]
    return unflatten(tree, copies)


def capture_calls(tracker: Any, nets: list[Network]) -> None:
    """Run ``init`` and one ``track`` on :func:`real_frame`, recording each network's arguments (one call
    per distinct input size) into ``Network.calls``. Every random state is left as it was."""
    originals: list[tuple[Network, Callable]] = []
    for n in nets:
        fn = getattr(n.module, n.method)
        originals.append((n, fn))

        def record(*args, _n=n, _fn=fn, **kwargs):
            shape = tuple(args[0].shape)
            if all(tuple(c[0].shape) != shape for c in _n.calls):
                _n.calls.append(_clone(args))
            return _fn(*args, **kwargs)

        object.__setattr__(n.module, n.method, record)
    generators = [
        (g, g.get_state())
        for n in nets
        if isinstance(g := getattr(n.module, "generator", None), torch.Generator)
    ]
    try:
        frame, box = real_frame()
        with torch.random.fork_rng(devices=[]):
            tracker.init(frame, box)
            tracker.track(frame)
    finally:
        for n, _fn in originals:
            if n.method in n.module.__dict__:
                del n.module.__dict__[n.method]
        for g, state in generators:
            g.set_state(state)


# -- export --------------------------------------------------------------------------------------------
class _Exported(nn.Module):
    """``module.method`` with flat tensor inputs and outputs, for ``torch.onnx.export``."""

    def __init__(self, net: Network, in_tree: Any):
        super().__init__()
        self.target = net.module
        self.method = net.method
        self.in_tree = in_tree
        self.out_tree: Any = None

    def forward(self, *flat: torch.Tensor):
        if self.in_tree is None:  # a stage's network: the image (and CGD's sampled latents z_x[, z_k])
            out = self.target(*flat)
        else:
            out = getattr(self.target, self.method)(*unflatten(self.in_tree, list(flat)))
        leaves, self.out_tree = flatten(out)
        return tuple(leaves)


def _example_inputs(net: Network, call: tuple) -> tuple[list[torch.Tensor], Any, list[str]]:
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


def _random_like(net: Network, flat: list[torch.Tensor], gen: torch.Generator) -> list[torch.Tensor]:
    """Random inputs of the same shapes: images uniform in their range (RGB [0, 1] for stages, BGR 0-255
    for tracker crops), latents N(0, I); the track branch gets the template branch's features of a random
    template (kernels of random noise would not be features the network can produce)."""
    if net.method == "forward":
        return [torch.rand(flat[0].shape, generator=gen)] + [
            torch.randn(t.shape, generator=gen) for t in flat[1:]
        ]
    if net.method == "template":
        return [torch.rand(flat[0].shape, generator=gen) * 255.0]
    z = torch.rand(1, 3, 127, 127, generator=gen) * 255.0
    with torch.inference_mode():
        kernels, _ = flatten(net.module.template(z))
    if [tuple(k.shape) for k in kernels] != [tuple(t.shape) for t in flat[1:]]:
        kernels = [torch.randn(t.shape, generator=gen) for t in flat[1:]]
    return [torch.rand(flat[0].shape, generator=gen) * 255.0] + [k.float() for k in kernels]


def _dynamic_axes(net: Network, in_names: list[str], out_names: list[str]) -> dict[str, dict[int, str]]:
    axes: dict[str, dict[int, str]] = {}
    first = in_names[0]
    axes[first] = {2: "height", 3: "width"}
    for name in in_names[1:]:
        if name == "z_x":
            axes[name] = {2: "height_4", 3: "width_4"}
    if net.method == "forward":
        for name in out_names:
            axes[name] = {2: "height", 3: "width"}
    elif net.method == "track":
        for name in out_names:
            axes[name] = {2: "score_h", 3: "score_w"}
    else:
        for name in out_names:
            axes[name] = {2: "kernel_h", 3: "kernel_w"}
    return axes


def _session(path: Path, threads: int | None = None, device: str = "cpu"):
    _, ort = require_onnx()
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = max(1, int(threads or torch.get_num_threads()))
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3  # warnings about unused initialisers are not the user's concern
    providers = ["CPUExecutionProvider"]
    if torch.device(device).type == "cuda" and "CUDAExecutionProvider" in ort.get_available_providers():
        providers.insert(0, "CUDAExecutionProvider")
    return ort.InferenceSession(str(path), sess_options=opts, providers=providers)


def _numpy(t: torch.Tensor) -> np.ndarray:
    return np.ascontiguousarray(t.detach().float().cpu().numpy())


def _max_diff(session, names: list[str], flat: list[torch.Tensor], reference: list[torch.Tensor]) -> float:
    """Max abs difference ORT vs torch over every output, scaled down by the output's magnitude when it
    exceeds 1 (so fp32 rounding of outputs in pixels is not counted as a difference); returns the raw
    max abs difference and raises nothing (the caller compares)."""
    outs = session.run(None, {n: _numpy(t) for n, t in zip(names, flat)})
    worst = 0.0
    for got, want in zip(outs, reference):
        want = _numpy(want)
        if got.shape != want.shape:
            return float("inf")
        worst = max(worst, float(np.max(np.abs(got - want))) if want.size else 0.0)
    return worst


def _tolerance(reference: list[torch.Tensor]) -> float:
    scale = max([float(t.detach().abs().max()) for t in reference if t.numel()] + [1.0])
    return TOLERANCE * scale


def _reference(exported: _Exported, flat: list[torch.Tensor]) -> list[torch.Tensor]:
    with torch.inference_mode():
        return [t.float() for t in exported(*flat)]


def _io_record(names: list[str], tensors: list[torch.Tensor], axes: dict | None) -> list[dict[str, Any]]:
    rec = []
    for name, t in zip(names, tensors):
        shape: list[Any] = list(t.shape)
        for axis, label in (axes or {}).get(name, {}).items():
            shape[axis] = label
        rec.append({"name": name, "shape": shape, "dtype": "float32"})
    return rec


_REGISTERED: set[int] = set()


def _register_symbolics(opset: int) -> None:
    """Symbolics the TorchScript exporter lacks: antialiased bilinear resizing (CGD shrinks its condition
    map with it) as ONNX ``Resize(antialias=1)``, which exists from opset 18."""
    if opset in _REGISTERED or opset < 18:
        return
    from torch.onnx import symbolic_helper as sh

    def upsample_bilinear2d_aa(g, x, output_size, align_corners, scale_factors):
        size = sh._maybe_get_const(output_size, "is")
        if sh._is_value(size) or not isinstance(size, (list, tuple)) or not size:
            raise NotExportableError("antialiased resize to a size that is not a constant")
        corners = bool(sh._maybe_get_const(align_corners, "b"))
        shape = g.op("Shape", x)
        nc = g.op(
            "Slice",
            shape,
            g.op("Constant", value_t=torch.tensor([0])),
            g.op("Constant", value_t=torch.tensor([2])),
        )
        sizes = g.op(
            "Concat", nc, g.op("Constant", value_t=torch.tensor(list(size), dtype=torch.int64)), axis_i=0
        )
        empty = g.op("Constant", value_t=torch.tensor([], dtype=torch.float32))
        return g.op(
            "Resize",
            x,
            empty,
            empty,
            sizes,
            antialias_i=1,
            mode_s="linear",
            coordinate_transformation_mode_s="align_corners" if corners else "half_pixel",
        )

    torch.onnx.register_custom_op_symbolic("aten::_upsample_bilinear2d_aa", upsample_bilinear2d_aa, opset)
    _REGISTERED.add(opset)


def _export_file(
    exported: _Exported,
    net: Network,
    flat: list[torch.Tensor],
    in_names: list[str],
    path: Path,
    opset: int,
    dynamic: bool,
) -> tuple[list[str], dict | None]:
    with torch.inference_mode():
        probe = exported(*flat)
    out_names = _leaf_names(exported.out_tree, "kernel" if net.method == "template" else "output")
    axes = _dynamic_axes(net, in_names, out_names) if dynamic else None
    del probe
    _register_symbolics(opset)
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # tracer warnings about Python ints: the shapes are checked below
        torch.onnx.export(
            exported,
            tuple(flat),
            str(path),
            input_names=in_names,
            output_names=out_names,
            dynamic_axes=axes,
            opset_version=opset,
            do_constant_folding=True,
            dynamo=False,
        )
    return out_names, axes


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:300]}" if text else type(exc).__name__


def export_network(net: Network, out: Path, opset: int, dynamic: bool) -> dict[str, Any]:
    """Export one network (one file, or one per input size when static) and check each file with ORT
    against torch on the recorded real inputs and on random inputs of the same shapes.

    Returns its manifest entry. Raises :class:`ParityError` when a file differs by more than the tolerance.
    """
    if not net.calls:
        raise NotExportableError(f"{net.role} {net.name}: never called on a real frame; nothing to export")
    gen = torch.Generator().manual_seed(0)
    examples = [_example_inputs(net, call) for call in net.calls]
    in_tree = examples[0][1]
    entry: dict[str, Any] = {
        "role": net.role,
        "name": net.name,
        "method": net.method,
        "weights_sha256": state_digest(net.module),
        "latent": "sample" if net.sampled else ("mean" if hasattr(net.module, "latent_mode") else None),
        "input_tree": in_tree,
        "dynamic": False,
        "files": [],
    }
    # eval mode: the exporter restores the wrapper's mode afterwards, recursively, so a wrapper left in
    # train mode would put the tracker's BatchNorms into train mode after the export
    exported = _Exported(net, in_tree).eval()

    def write(stem: str, group: list[tuple], dyn: bool) -> list[dict[str, Any]]:
        flat0, _, names = group[0]
        path = out / f"{stem}.onnx"
        out_names, axes = _export_file(exported, net, flat0, names, path, opset, dyn)
        session = _session(path, threads=1)
        diffs = {"real": 0.0, "random": 0.0}
        for flat, _, _ in group:
            for kind, inputs in (("real", flat), ("random", _random_like(net, flat, gen))):
                ref = _reference(exported, inputs)
                d = _max_diff(session, names, inputs, ref)
                if not d <= _tolerance(ref):
                    raise ParityError(
                        f"{path.name}: ONNX Runtime differs from torch by {d:.3g} on {kind} "
                        f"inputs of shape {tuple(inputs[0].shape)} (tolerance {TOLERANCE:g})"
                    )
                diffs[kind] = max(diffs[kind], d)
        ref_out = _reference(exported, flat0)
        from .weights import sha256_file

        return [
            {
                "file": path.name,
                "sha256": sha256_file(path),
                "inputs": _io_record(names, flat0, axes),
                "outputs": _io_record(out_names, ref_out, axes),
                "max_abs_diff": diffs,
            }
        ]

    entry["output_tree"] = None
    if dynamic:
        try:
            entry["files"] = write(net.key, examples, True)
            entry["dynamic"] = True
        except (NightTrackError, RuntimeError, ValueError, TypeError, IndexError) as exc:
            # the network's code fixes a size somewhere (a Python int from a shape): static files instead
            entry["dynamic_reason"] = _one_line(exc)
            log.warning(
                "%s: no dynamic export (%s); one file per input size", net.key, entry["dynamic_reason"]
            )
            (out / f"{net.key}.onnx").unlink(missing_ok=True)
    if not entry["dynamic"]:
        for example in examples:
            h, w = example[0][0].shape[2:]
            entry["files"] += write(f"{net.key}_{h}x{w}", [example], False)
    entry["output_tree"] = exported.out_tree
    return entry


def crop_sizes(tracker: Any) -> dict[str, int]:
    """The tracker's template and search crop sides (px)."""
    p = getattr(tracker, "params", None)
    return {
        "template": int(getattr(p, "exemplar_size", 127)),
        "search": int(getattr(p, "instance_size", 255)),
    }


def export_chain(
    spec: Any,
    out: str | os.PathLike,
    opset: int = DEFAULT_OPSET,
    dynamic: bool = False,
    tracker: Any = None,
) -> dict[str, Any]:
    """Export every network of the chain ``spec`` (a :class:`~nighttrack.pipeline.RunSpec`) to ``out``.

    Each file is checked with ONNX Runtime against torch (max abs difference <= :data:`TOLERANCE` on a
    real frame's crops and on random inputs). Networks that cannot be exported are listed under
    ``skipped`` with their one-line reason. Writes ``out/manifest.json`` and returns it.

    Args:
        spec: the chain; exported in fp32 whatever its precision.
        out: the export folder (created; existing files of the same names are replaced).
        opset: ONNX opset version.
        dynamic: free H and W where the network allows it (else, with the reason in the manifest, one
            file per input size, as without it).
        tracker: the torch tracker of ``spec`` (fp32, torch backend), built here unless given.
    """
    onnx, ort = require_onnx("nighttrack export")

    from . import __version__
    from .io import atomic_write_json

    torch_spec = spec.replace(backend="torch", onnx_dir=None, precision="fp32")
    if tracker is None:
        tracker = torch_spec.build_tracker()
    torch_spec = torch_spec.resolved()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    nets, skipped = networks_of(tracker)
    capture_calls(tracker, nets)
    tic = time.perf_counter()
    entries = []
    for net in nets:
        try:
            entries.append(export_network(net, out, opset, dynamic))
        except NotExportableError as exc:
            skipped.append({"role": net.role, "name": net.name, "reason": str(exc)})
    chain = _chain_record(torch_spec)
    manifest = {
        "format": FORMAT,
        "chain": chain,
        "run_name": torch_spec.run_name,
        "crop_sizes": crop_sizes(tracker),
        "opset": opset,
        "dynamic": dynamic,
        "tolerance": TOLERANCE,
        "networks": entries,
        "skipped": skipped,
        "software": {
            "nighttrack": __version__,
            "torch": torch.__version__,
            "onnx": onnx.__version__,
            "onnxruntime": ort.__version__,
        },
        "export_seconds": round(time.perf_counter() - tic, 3),
    }
    atomic_write_json(out / MANIFEST, manifest)
    return manifest


def _chain_record(spec: Any) -> dict[str, Any]:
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


# -- the cache -----------------------------------------------------------------------------------------
def cache_key(torch_spec: Any, tracker: Any, opset: int, dynamic: bool) -> str:
    """sha256 over what the exported files depend on: the chain, the weights actually loaded, the export
    options and the exporter's versions."""

    from . import __version__

    onnx, _ = require_onnx()
    nets, _ = networks_of(tracker)
    record = {
        "chain": _chain_record(torch_spec),
        "weights": [state_digest(n.module) for n in nets],
        "opset": opset,
        "dynamic": dynamic,
        "format": FORMAT,
        "versions": [__version__, torch.__version__, onnx.__version__],
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()


def cache_root() -> Path:
    """``$NIGHTTRACK_HOME/onnx``: exports made on the fly by the ORT backend."""
    from .weights import nighttrack_home

    return nighttrack_home() / "onnx"


def cached_export(torch_spec: Any, tracker: Any, opset: int = DEFAULT_OPSET, dynamic: bool = False) -> Path:
    """The cache folder of this chain's export, exported (atomically: a temporary folder renamed) first
    when it is not there yet."""
    key = cache_key(torch_spec, tracker, opset, dynamic)
    folder = cache_root() / f"{shorten(torch_spec.run_name)}-{key[:16]}"  # the key identifies it
    if (folder / MANIFEST).is_file():
        return folder
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        log.info("exporting %s to ONNX into %s", torch_spec.run_name, folder)
        export_chain(torch_spec, tmp, opset=opset, dynamic=dynamic, tracker=tracker)
        try:
            os.replace(tmp, folder)
        except OSError:  # another process exported the same chain meanwhile: theirs is as good
            if not (folder / MANIFEST).is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return folder


# -- ORT sessions behind the torch interfaces ------------------------------------------------------------
class OrtNetwork:
    """The sessions of one exported network: one with free H and W, or one per input size.

    Args:
        entry: the network's manifest entry.
        folder: the export folder.
        device: torch device of the tracker (CUDA uses ORT's CUDA provider where installed).
        threads: ORT intra-op threads (default: torch's thread count).
    """

    def __init__(self, entry: dict[str, Any], folder: Path, device: str = "cpu", threads: int | None = None):
        self.entry = entry
        self.key = f"{entry['role']}-{entry['name']}"
        self.sessions: dict[tuple[int, int] | None, Any] = {}
        for f in entry["files"]:
            shape = f["inputs"][0]["shape"]
            size = None if entry["dynamic"] else (int(shape[2]), int(shape[3]))
            self.sessions[size] = _session(folder / f["file"], threads, device)
        self.input_names = [i["name"] for i in entry["files"][0]["inputs"]]
        self.out_tree = entry["output_tree"]

    def run(self, inputs: list[np.ndarray]) -> list[np.ndarray]:
        """Run on flat float32 arrays (the first one's H and W choose the session)."""
        h, w = inputs[0].shape[2:]
        session = self.sessions.get(None) or self.sessions.get((h, w))
        if session is None:
            sizes = ", ".join(f"{a}x{b}" for a, b in self.sessions if a is not None)
            raise InputContractError(
                f"{self.key}: exported for input sizes {sizes}, got {h}x{w}; "
                "export again with --dynamic, or with these crop sizes"
            )
        return session.run(None, dict(zip(self.input_names, inputs)))


def _to_torch(arrays: list[np.ndarray], device: torch.device) -> list[torch.Tensor]:
    return [torch.from_numpy(a).to(device) for a in arrays]


def _attach_stage_net(module: nn.Module, ort_net: OrtNetwork, sampled: bool) -> None:
    def forward(x: torch.Tensor, *args: Any, **kwargs: Any) -> Any:
        feeds = [_numpy(x)]
        if sampled:  # the same draws as torch: the network's own sampler, generator and order
            zx, zk = module.sample_latents(x.shape[0], x.shape[2], x.shape[3], x.device)
            feeds += [_numpy(zx)] + ([_numpy(zk)] if zk is not None else [])
        outs = _to_torch(ort_net.run(feeds), x.device)
        return unflatten(ort_net.out_tree, outs)

    object.__setattr__(module, "forward", forward)


def _attach_tracker_net(module: nn.Module, template: OrtNetwork, track: OrtNetwork) -> None:
    def template_fn(z: torch.Tensor) -> list[np.ndarray]:
        # the features stay ORT arrays: the tracker keeps them opaque and hands them back to track()
        return template.run([_numpy(z)])

    def track_fn(x: torch.Tensor, features: list[np.ndarray]) -> Any:
        outs = _to_torch(track.run([_numpy(x)] + list(features)), x.device)
        return unflatten(track.out_tree, outs)

    object.__setattr__(module, "template", template_fn)
    object.__setattr__(module, "track", track_fn)


def _compare_chain(manifest: dict[str, Any], torch_spec: Any, folder: Path) -> None:

    mine = _chain_record(torch_spec)
    theirs = manifest.get("chain", {})
    skip = ("tracker_weights", "enhancer_weights", "denoiser_weights", "device")  # checked by digest
    diff = sorted(
        k
        for k in set(mine) | set(theirs)
        if k not in skip and json.loads(json.dumps(mine.get(k))) != theirs.get(k)
    )
    if diff:
        raise InputContractError(
            f"{folder}: exported from another chain (differs in {', '.join(diff)}: "
            f"{manifest.get('run_name')}); pass the same chain options or export again"
        )


def attach(tracker: Any, folder: str | os.PathLike, torch_spec: Any | None = None) -> Any:
    """Swap the tracker's networks for ORT sessions of the export ``folder`` (in place); returns it.

    The stages and networks listed as skipped keep running in torch (a warning names each). With
    ``torch_spec``, the folder's chain and weights digests must match it.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    if torch_spec is not None:
        _compare_chain(manifest, torch_spec, folder)
    nets, not_exportable = networks_of(tracker)
    entries = {(e["role"], e["name"]): e for e in manifest["networks"]}
    device = str(getattr(tracker, "device", "cpu"))
    for item in not_exportable + manifest.get("skipped", []):
        if item["role"] != "tracker":
            log.warning("onnxruntime backend: %s; it runs in torch", item["reason"], extra=_once())
    attached: dict[str, OrtNetwork] = {}
    for net in nets:
        entry = entries.get((net.role, net.name))
        if entry is None:
            continue
        digest = state_digest(net.module)
        if entry.get("weights_sha256") not in (None, digest):
            raise InputContractError(
                f"{folder}: {net.key} was exported from other weights "
                f"(sha256 {entry['weights_sha256'][:12]}, loaded {str(digest)[:12]}); "
                "export again"
            )
        attached[net.role] = OrtNetwork(entry, folder, device)
        if net.method == "forward":
            _attach_stage_net(net.module, attached[net.role], net.sampled)
    if "template" in attached and "track" in attached:
        _attach_tracker_net(tracker.net, attached["template"], attached["track"])
    tracker.onnx_folder = folder
    return tracker


def _once() -> dict:
    from .logs import ONCE

    return ONCE


def build_tracker(spec: Any) -> Any:
    """The tracker of ``spec`` (``backend="onnxruntime"``) with its networks run by ONNX Runtime: from
    ``spec.onnx_dir`` when given, else from the cache (exported on first use)."""
    require_onnx()
    torch_spec = spec.replace(backend="torch", onnx_dir=None, precision="fp32")
    tracker = torch_spec.build_tracker()
    torch_spec = torch_spec.resolved()
    folder = Path(spec.onnx_dir) if spec.onnx_dir else cached_export(torch_spec, tracker)
    return attach(tracker, folder, torch_spec)


def format_manifest(manifest: dict[str, Any], folder: Path | None = None) -> str:
    """The export as a table: file, input shapes, max abs difference on real and random inputs."""
    lines = []
    header = f"{'file':<40}{'inputs':<44}{'max |ORT - torch|: real':>24}{'random':>12}"
    lines += [header, "-" * len(header)]
    for e in manifest["networks"]:
        for f in e["files"]:
            shapes = ", ".join("x".join(str(s) for s in i["shape"]) for i in f["inputs"])
            d = f["max_abs_diff"]
            lines.append(f"{f['file']:<40}{shapes[:43]:<44}{d['real']:>24.2e}{d['random']:>12.2e}")
    for s in manifest.get("skipped", []):
        lines.append(f"not exported: {s['reason']}")
    where = f" in {folder}" if folder is not None else ""
    sizes = manifest["crop_sizes"]
    lines.append(
        f"{sum(len(e['files']) for e in manifest['networks'])} files{where}; crops: template "
        f"{sizes['template']}, search {sizes['search']}; opset {manifest['opset']}; "
        f"tolerance {manifest['tolerance']:g}"
    )
    return "\n".join(lines)
