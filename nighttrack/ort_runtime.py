"""ONNX Runtime sessions of an export folder as the tracker's and the stages' networks.

The tracker is built in torch as usual (its maths, crops and stage code are what run); then each exported
network is swapped for an :class:`OrtModule`: :class:`OrtStageNet` as a stage's ``net`` (its
``forward``), :class:`OrtTrackerNet` as the tracker's ``net`` (its ``template`` and ``track``
branches). Each holds the torch module its files were exported from as ``reference``: its
``state_dict`` is that module's (so the manifests' weight digests are those of the loaded weights), and
whatever the tracker or the stage reads from the network besides those methods (CGD's latent sampler,
DCE++'s scale factor) is read from it. The tracker, :class:`~nighttrack.chain.StageChain` and the
runner see the interfaces they know.

``precision="int8"`` runs the quantized files of a folder exported with ``--quantize int8``
(:mod:`nighttrack.onnx_quantize`), for the networks the manifest keeps in int8; the others run their
fp32 files.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .errors import InputContractError
from .manifest import state_digest
from .modes import check_mode
from .onnx_common import (
    ONNX_PRECISIONS,
    chain_record,
    networks_of,
    once,
    read_manifest,
    require_onnx,
    session,
    to_numpy,
    unflatten,
)

log = logging.getLogger(__name__)


class OrtNetwork:
    """The sessions of one exported network: one with free H and W, or one per input size.

    Args:
        entry: the network's manifest entry.
        folder: the export folder.
        device: torch device of the tracker (CUDA uses ORT's CUDA provider where installed).
        threads: ORT intra-op threads (default: torch's thread count).
        precision: ``fp32`` (the exported files) or ``int8`` (their quantized copies, ``entry["int8"]``).
    """

    def __init__(
        self,
        entry: dict[str, Any],
        folder: Path,
        device: str = "cpu",
        threads: int | None = None,
        precision: str = "fp32",
    ):
        self.entry = entry
        self.key = f"{entry['role']}-{entry['name']}"
        self.precision = precision
        self.sessions: dict[tuple[int, int] | None, Any] = {}
        files = entry["files"]
        quantized = {q["source"]: q["file"] for q in (entry.get("int8") or {}).get("files", [])}
        for f in files:
            shape = f["inputs"][0]["shape"]
            size = None if entry["dynamic"] else (int(shape[2]), int(shape[3]))
            name = f["file"]
            if precision == "int8":
                if name not in quantized:
                    raise InputContractError(
                        f"{folder}: {self.key} has no int8 file for {name}; export with --quantize int8"
                    )
                name = quantized[name]
            self.sessions[size] = session(Path(folder) / name, threads, device)
        self.input_names = [i["name"] for i in files[0]["inputs"]]
        self.out_tree = entry["output_tree"]

    def run(self, inputs: list[np.ndarray]) -> list[np.ndarray]:
        """Run on flat float32 arrays (the first one's H and W choose the session)."""
        h, w = inputs[0].shape[2:]
        sess = self.sessions.get(None) or self.sessions.get((h, w))
        if sess is None:
            sizes = ", ".join(f"{a}x{b}" for a, b in self.sessions if a is not None)
            raise InputContractError(
                f"{self.key}: exported for input sizes {sizes}, got {h}x{w}; "
                "export again with --dynamic, or with these crop sizes"
            )
        return sess.run(None, dict(zip(self.input_names, inputs)))


def _to_torch(arrays: list[np.ndarray], device: torch.device) -> list[torch.Tensor]:
    return [torch.from_numpy(a).to(device) for a in arrays]


class OrtModule(nn.Module):
    """A network computed by ONNX Runtime in place of the torch module ``reference`` it was exported from.

    ``state_dict`` is the reference's (its weights are what the files hold); attributes this class does
    not define are the reference's.
    """

    def __init__(self, reference: nn.Module):
        super().__init__()
        self.reference = reference
        self.training = reference.training  # its own flag only: the reference's modules keep theirs

    def state_dict(self, *args: Any, **kwargs: Any) -> Any:  # the weights the files were exported from
        return self.reference.state_dict(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(super().__getattr__("reference"), name)


class OrtStageNet(OrtModule):
    """A stage's network (``forward`` on the RGB [0, 1] tensor the stage hands it) run by ORT.

    Args:
        reference: the torch network (``stage.net``).
        ort_net: its sessions.
        sampled: CGD ``latent=sample``: the latents are drawn by the reference's own sampler (same
            generator, same order as torch) and fed as inputs.
    """

    def __init__(self, reference: nn.Module, ort_net: OrtNetwork, sampled: bool = False):
        super().__init__(reference)
        self.ort_net = ort_net
        self.sampled = sampled

    def forward(self, x: torch.Tensor, *args: Any, **kwargs: Any) -> Any:
        feeds = [to_numpy(x)]
        if self.sampled:
            zx, zk = self.reference.sample_latents(x.shape[0], x.shape[2], x.shape[3], x.device)
            feeds += [to_numpy(zx)] + ([to_numpy(zk)] if zk is not None else [])
        outs = _to_torch(self.ort_net.run(feeds), x.device)
        return unflatten(self.ort_net.out_tree, outs)


class OrtTrackerNet(OrtModule):
    """The tracker's network: its template branch and its track branch run by ORT.

    The template features stay ORT arrays: the tracker keeps them opaque and hands them back to
    :meth:`track`.
    """

    def __init__(self, reference: nn.Module, template: OrtNetwork, track: OrtNetwork):
        super().__init__(reference)
        self.ort_template = template
        self.ort_track = track

    def template(self, z: torch.Tensor) -> list[np.ndarray]:
        """Template crop N x 3 x 127 x 127 BGR 0-255 -> the template features (flat list of arrays)."""
        return self.ort_template.run([to_numpy(z)])

    def track(self, x: torch.Tensor, features: list[np.ndarray]) -> Any:
        """Search crop N x 3 x S x S BGR 0-255 and the template features -> the heads' outputs."""
        outs = _to_torch(self.ort_track.run([to_numpy(x)] + list(features)), x.device)
        return unflatten(self.ort_track.out_tree, outs)


def attach_stage(stage: nn.Module, ort_net: OrtNetwork, sampled: bool = False) -> OrtStageNet:
    """Set ``stage.net`` to an :class:`OrtStageNet` of ``ort_net``; returns it."""
    reference = stage.net
    if isinstance(reference, OrtModule):
        reference = reference.reference
    stage.net = OrtStageNet(reference, ort_net, sampled)
    return stage.net


def attach_tracker_net(tracker: Any, template: OrtNetwork, track: OrtNetwork) -> OrtTrackerNet:
    """Set ``tracker.net`` to an :class:`OrtTrackerNet` of the two branches; returns it."""
    reference = tracker.net
    if isinstance(reference, OrtModule):
        reference = reference.reference
    tracker.net = OrtTrackerNet(reference, template, track)
    return tracker.net


def compare_chain(manifest: dict[str, Any], torch_spec: Any, folder: Path) -> None:
    """One-line error when the export folder holds another chain than ``torch_spec``'s."""
    mine = chain_record(torch_spec)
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


def network_precision(entry: dict[str, Any], precision: str) -> str:
    """The precision a network runs in: ``int8`` only where asked and the manifest keeps it in int8."""
    q = entry.get("int8") or {}
    return "int8" if precision == "int8" and q.get("files") and q.get("keep", True) else "fp32"


def attach(
    tracker: Any,
    folder: str | os.PathLike,
    torch_spec: Any | None = None,
    precision: str = "fp32",
    digests: dict[str, str | None] | None = None,
) -> Any:
    """Swap the tracker's networks for ORT sessions of the export ``folder`` (in place); returns it.

    The stages and networks listed as skipped keep running in torch (a warning names each). With
    ``torch_spec``, the folder's chain and weights digests must match it (``digests``: network key ->
    :func:`~nighttrack.manifest.state_digest` of the loaded weights, when the caller has them).
    ``precision="int8"`` needs a folder exported with ``--quantize int8``.
    """
    check_mode("onnxruntime precision", precision, ONNX_PRECISIONS)
    folder = Path(folder)
    manifest = read_manifest(folder)
    if precision == "int8" and not manifest.get("quantization"):
        raise InputContractError(
            f"{folder}: no int8 files (exported without --quantize int8); export with --quantize int8"
        )
    if torch_spec is not None:
        compare_chain(manifest, torch_spec, folder)
    nets, not_exportable = networks_of(tracker)
    entries = {(e["role"], e["name"]): e for e in manifest["networks"]}
    device = str(getattr(tracker, "device", "cpu"))
    for item in not_exportable + manifest.get("skipped", []):
        if item["role"] != "tracker":
            log.warning("onnxruntime backend: %s; it runs in torch", item["reason"], extra=once())
    attached: dict[str, OrtNetwork] = {}
    for net in nets:
        entry = entries.get((net.role, net.name))
        if entry is None:
            continue
        digest = digests[net.key] if digests else state_digest(net.module)
        if entry.get("weights_sha256") not in (None, digest):
            raise InputContractError(
                f"{folder}: {net.key} was exported from other weights "
                f"(sha256 {entry['weights_sha256'][:12]}, loaded {str(digest)[:12]}); "
                "export again"
            )
        attached[net.role] = OrtNetwork(entry, folder, device, precision=network_precision(entry, precision))
        if net.method == "forward":
            attach_stage(net.owner, attached[net.role], net.sampled)
    if "template" in attached and "track" in attached:
        attach_tracker_net(tracker, attached["template"], attached["track"])
    tracker.onnx_folder = folder
    tracker.onnx_precision = precision
    return tracker


def build_tracker(spec: Any) -> Any:
    """The tracker of ``spec`` (``backend="onnxruntime"``) with its networks run by ONNX Runtime: from
    ``spec.onnx_dir`` when given, else from the cache (exported on first use; fp32 only: int8 files are
    calibrated on data the user chooses, with ``nighttrack export --quantize int8``)."""
    from .onnx_export import cached_export

    require_onnx()
    precision = "int8" if spec.precision == "int8" else "fp32"
    if precision == "int8" and not spec.onnx_dir:
        raise InputContractError(
            "--precision int8 with --backend onnxruntime needs --onnx-dir: a folder of "
            "`nighttrack export --quantize int8` (calibrated on the data you choose)"
        )
    torch_spec = spec.replace(backend="torch", onnx_dir=None, precision="fp32")
    tracker = torch_spec.build_tracker()
    torch_spec = torch_spec.resolved()
    # the weights are hashed once, for the cache key and for the check of the folder's files
    digests = {net.key: state_digest(net.module) for net in networks_of(tracker)[0]}
    folder = Path(spec.onnx_dir) if spec.onnx_dir else cached_export(torch_spec, tracker, digests=digests)
    return attach(tracker, folder, torch_spec, precision=precision, digests=digests)
