"""The run's record beside its results: ``manifest.json`` (the run, weights digests, software versions).

* :func:`describe_run`: a JSON-able record of a :class:`~nighttrack.pipeline.RunSpec` and the tracker it
  built: every field, the sha256 of the weights files and of the state_dicts actually loaded.
* :func:`write_manifest`: writes it with the software versions, refusing a folder that holds another
  run's results.
* :func:`read_manifest`: the chain record of a results folder, for the tools that read results.
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DataFormatError, InputContractError


def state_digest(module: Any) -> str | None:
    """sha256 over a module's state_dict (keys, dtypes, shapes, bytes), or ``None`` without parameters.

    It identifies the weights actually loaded, however they were resolved (path, registered name,
    bundled default).
    """
    import torch

    if not isinstance(module, torch.nn.Module):
        return None
    state = module.state_dict()
    if not state:
        return None
    h = hashlib.sha256()
    for key, value in state.items():
        t = value.detach().cpu().reshape(-1).contiguous()
        h.update(f"{key}:{t.dtype}:{tuple(value.shape)}".encode())
        h.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def file_digest(weights: str | None) -> str | None:
    if weights is None:
        return None
    path = Path(os.fspath(weights)).expanduser()
    if not path.is_file():
        return None
    from .weights import sha256_file

    return sha256_file(path)


def describe_run(spec: Any, tracker: Any = None) -> dict[str, Any]:
    """A JSON-able record of run ``spec`` for manifests: every field, plus sha256 of weights files and of
    the state_dicts actually loaded (the tracker is built here unless given)."""
    from .precision import precision_record

    record: dict[str, Any] = asdict(spec)
    if spec.backend == "torch":  # absent by default: manifests written before the field still match
        del record["backend"], record["onnx_dir"]
    # The precision the numbers come from (a fp32 run and an auto run on an AVX2 CPU are the same
    # chain); what was requested and the CPU it was decided on go in "precision_record", which the
    # manifest guard does not compare (the same chain on another machine is the same chain).
    record["precision"] = spec.resolved_precision
    if spec.backend == "torch":
        record["precision_record"] = precision_record(spec.precision, spec.device)
    else:  # the backend decides what runs (onnxruntime: its fp32 or int8 files), not torch's autocast
        rec = precision_record("fp32", spec.device)
        rec.update(requested=spec.precision, resolved=spec.resolved_precision, emulated=False)
        record["precision_record"] = {**rec, "backend": spec.backend}
    if tracker is None:
        tracker = spec.build_tracker()
    record["run_name"] = spec.run_name
    record["tracker_variant"] = getattr(tracker, "variant", spec.variant)
    record["tracker_preset"] = getattr(tracker, "preset", spec.preset)
    chain = getattr(tracker, "preprocess", None)
    stages: dict[str, Any] = {}
    if chain is not None:
        for stage in list(chain.template_stages) + list(chain.search_stages):
            name = getattr(stage, "name", type(stage).__name__)
            stages[name] = state_digest(getattr(stage, "net", stage))
    record["template_stages"] = chain.names("template") if chain is not None else []
    record["search_stages"] = chain.names("search") if chain is not None else []
    record["state_sha256"] = {"tracker": state_digest(getattr(tracker, "net", None)), **stages}
    record["file_sha256"] = {
        "tracker": file_digest(spec.tracker_weights),
        "enhancer": file_digest(spec.enhancer_weights),
        "denoiser": file_digest(spec.denoiser_weights),
    }
    return record


MANIFEST_NAME = "manifest.json"
#: Chain-record keys that describe the machine, not the chain (not compared by :func:`write_manifest`):
#: ``precision_record`` (requested / resolved precision and CPU capability, see nighttrack.precision).
MACHINE_KEYS = ("precision_record",)
#: Chain-record keys added after the first manifests, with the value every earlier run had: a manifest
#: without the key and one holding this value describe the same chain.
ADDED_KEYS: dict[str, Any] = {"backend": "torch", "onnx_dir": None, "denoise_crops": "both"}


def comparable_chain(chain: dict[str, Any]) -> dict[str, Any]:
    """The chain record as the manifest guard compares it: no machine keys, added keys at their default
    value left out (so results written before a key existed still match a chain that keeps its default)."""
    return {
        k: v
        for k, v in chain.items()
        if k not in MACHINE_KEYS and not (k in ADDED_KEYS and v == ADDED_KEYS[k])
    }


def software_versions() -> dict[str, str]:
    """Versions of Python and the libraries a run depends on, for manifests."""
    import platform

    import cv2
    import torch

    from . import __version__

    return {
        "nighttrack": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "platform": platform.platform(),
    }


def write_manifest(results_dir: str | os.PathLike, chain: dict[str, Any], overwrite: bool = False) -> Path:
    """Write ``<results_dir>/manifest.json``: the chain (names, weights with sha256, options) and versions.

    An existing manifest describing another chain means the folder holds another run's results: that is an
    error unless ``overwrite`` (which reruns every sequence anyway).

    Raises:
        InputContractError: the folder holds results of a different chain (names both).
    """
    import json

    from .io import atomic_write_json

    path = Path(results_dir) / MANIFEST_NAME
    if path.is_file() and not overwrite:
        try:
            old = json.loads(path.read_text(encoding="utf-8")).get("chain")
        except (OSError, ValueError, AttributeError):
            old = None
        # precision_record names this machine's CPU: the same chain run on another CPU is the same chain
        new = comparable_chain(json.loads(json.dumps(chain)))
        old = None if old is None else comparable_chain(old)
        if old is not None and old != new:
            diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            raise InputContractError(
                f"{path}: these results come from another chain (differs in {', '.join(diff)}); "
                "use --name for a new run name or --overwrite to replace them"
            )
    manifest = {
        "chain": chain,
        "software": software_versions(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    return atomic_write_json(path, manifest)


def read_manifest(results_dir: str | os.PathLike) -> dict[str, Any] | None:
    """The chain record (``manifest["chain"]``, see :func:`describe_run`) of ``<results_dir>/manifest.json``;
    ``None`` when the folder has no manifest (results written by other toolkits).

    Raises:
        DataFormatError: a manifest that is not JSON or holds no ``chain`` object (names the file).
    """
    import json

    path = Path(results_dir) / MANIFEST_NAME
    if not path.is_file():
        return None
    try:
        chain = json.loads(path.read_text(encoding="utf-8")).get("chain")
    except (ValueError, AttributeError) as exc:
        raise DataFormatError(
            f"{path}: not a manifest (expected JSON with a 'chain' object): {exc}"
        ) from None
    if not isinstance(chain, dict):
        raise DataFormatError(f"{path}: not a manifest (expected a JSON object with a 'chain' object)")
    return chain
