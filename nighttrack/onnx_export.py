"""ONNX export of a chain's networks: each file checked with ONNX Runtime against torch, a manifest, and
the export cache of the ``onnxruntime`` backend.

CGDenoiser: with ``latent=mean`` the zero latent is folded into the graph (deterministic); with
``latent=sample`` the latents ``z_x`` (and ``z_k`` with MKCR) are extra inputs, drawn in Python by the
network's own ``sample_latents`` (same generator, same order as torch). ``latent=ensemble:K`` is not
exported (one-line reason); such a stage, and every stage without a network (gamma, CLAHE, NLM,
bilateral), keeps running in Python.

Files: ``<role>-<name>[_<H>x<W>].onnx`` (static files carry the input size; ``dynamic=True`` gives one
file per network with free H and W where the network allows it) and ``manifest.json`` (inputs, outputs,
shapes, dtypes, the weights' sha256, the crop sizes, the measured max abs differences). With
``quantize="int8"`` (:mod:`nighttrack.onnx_quantize`) each network also gets ``<stem>.int8.onnx``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .errors import InputContractError, NightTrackError
from .io import atomic_write_json, make_temp_dir
from .loop import one_line
from .manifest import state_digest
from .onnx_common import (
    DEFAULT_OPSET,
    FORMAT,
    MANIFEST,
    TOLERANCE,
    Network,
    NotExportableError,
    ParityError,
    chain_record,
    clone_call,
    example_inputs,
    flatten,
    leaf_names,
    networks_of,
    recording,
    require_onnx,
    to_numpy,
    unflatten,
)
from .onnx_common import session as ort_session
from .paths import shorten, temp_prefix

log = logging.getLogger(__name__)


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


def capture_calls(tracker: Any, nets: list[Network]) -> None:
    """Run ``init`` and one ``track`` on :func:`real_frame`, recording each network's arguments (one call
    per distinct input size) into ``Network.calls``. Every random state is left as it was."""

    def first_per_size(n: Network, args: tuple) -> None:
        shape = tuple(args[0].shape)
        if all(tuple(c[0].shape) != shape for c in n.calls):
            n.calls.append(clone_call(args))

    frame, box = real_frame()
    with recording(nets, first_per_size):
        tracker.init(frame, box)
        tracker.track(frame)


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


def _max_diff(session, names: list[str], flat: list[torch.Tensor], reference: list[torch.Tensor]) -> float:
    """Max abs difference ORT vs torch over every output, scaled down by the output's magnitude when it
    exceeds 1 (so fp32 rounding of outputs in pixels is not counted as a difference); returns the raw
    max abs difference and raises nothing (the caller compares)."""
    outs = session.run(None, {n: to_numpy(t) for n, t in zip(names, flat)})
    worst = 0.0
    for got, want in zip(outs, reference):
        want = to_numpy(want)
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
    out_names = leaf_names(exported.out_tree, "kernel" if net.method == "template" else "output")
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


def export_network(net: Network, out: Path, opset: int, dynamic: bool) -> dict[str, Any]:
    """Export one network (one file, or one per input size when static) and check each file with ORT
    against torch on the recorded real inputs and on random inputs of the same shapes.

    Returns its manifest entry. Raises :class:`ParityError` when a file differs by more than the tolerance.
    """
    if not net.calls:
        raise NotExportableError(f"{net.role} {net.name}: never called on a real frame; nothing to export")
    gen = torch.Generator().manual_seed(0)
    examples = [example_inputs(net, call) for call in net.calls]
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
        session = ort_session(path, threads=1)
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
            entry["dynamic_reason"] = one_line(exc)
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
    quantize: str | None = None,
    calibration: Any = None,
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
        quantize: ``"int8"``: also an int8 copy of each file
            (:func:`nighttrack.onnx_quantize.quantize_export`), calibrated on ``calibration`` (a
            :class:`~nighttrack.onnx_quantize.Calibration`).
    """
    if quantize not in (None, "none", "int8"):
        raise InputContractError(f"--quantize: expected none or int8, got {quantize!r}")
    if quantize == "int8" and calibration is None:
        raise InputContractError("--quantize int8 needs calibration data (--calibration DIR)")
    onnx, ort = require_onnx("nighttrack export")

    from . import __version__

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
    chain = chain_record(torch_spec)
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
    if quantize == "int8":
        from .onnx_quantize import quantize_export

        quantize_export(manifest, out, tracker, nets, calibration)
    atomic_write_json(out / MANIFEST, manifest)
    return manifest


# -- the cache -----------------------------------------------------------------------------------------
def cache_key(
    torch_spec: Any, tracker: Any, opset: int, dynamic: bool, digests: dict[str, str | None] | None = None
) -> str:
    """sha256 over what the exported files depend on: the chain, the weights actually loaded, the export
    options and the exporter's versions. ``digests``: network key -> :func:`state_digest`, when the
    caller has them already (hashing a ResNet-50 tracker's weights takes about 0.2 s)."""

    from . import __version__

    onnx, _ = require_onnx()
    nets, _ = networks_of(tracker)
    record = {
        "chain": chain_record(torch_spec),
        "weights": [digests[n.key] if digests else state_digest(n.module) for n in nets],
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


def cached_export(
    torch_spec: Any,
    tracker: Any,
    opset: int = DEFAULT_OPSET,
    dynamic: bool = False,
    digests: dict[str, str | None] | None = None,
) -> Path:
    """The cache folder of this chain's export, exported (atomically: a temporary folder renamed) first
    when it is not there yet (``digests``: as :func:`cache_key`'s)."""
    key = cache_key(torch_spec, tracker, opset, dynamic, digests)
    folder = cache_root() / f"{shorten(torch_spec.run_name)}-{key[:16]}"  # the key identifies it
    if (folder / MANIFEST).is_file():
        return folder
    tmp = make_temp_dir(folder.parent, temp_prefix(folder.name))  # 0777 & ~umask, not mkdtemp's 0700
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
    q = manifest.get("quantization")
    if q:
        lines.append("")
        head = f"{'int8 file':<46}{'calibration crops':>18}{'val crops':>10}{'PSNR vs fp32 (dB)':>19}"
        lines += [head, "-" * len(head)]
        for e in manifest["networks"]:
            for f in (e.get("int8") or {}).get("files", []):
                psnr = f.get("val_psnr_db")
                lines.append(
                    f"{f['file']:<46}{f['calibration_crops']:>18}{f.get('val_crops', 0):>10}"
                    + (f"{psnr:>19.2f}" if psnr is not None else f"{'-':>19}")
                )
        cal = q["calibration"]
        lines.append(
            f"calibration: {cal.get('benchmark', '?')} (seed {cal.get('seed', '?')}, {cal.get('split', '?')} "
            f"split), {len(cal['sequences'])} sequences, sha256 {cal['sha256'][:16]}; validation: "
            f"{len(q['validation']['sequences'])} other sequences"
        )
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
