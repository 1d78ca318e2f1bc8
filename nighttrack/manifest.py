"""The run's record beside its results: ``manifest.json`` (the run, weights digests, software versions).

* :func:`describe_run`: a JSON-able record of a :class:`~nighttrack.pipeline.RunSpec` and the tracker it
  built: every field, the sha256 of the weights files and of the state_dicts actually loaded.
* :func:`write_manifest`: writes it with the software versions, refusing a folder that holds another
  run's results.
* :func:`read_manifest`: the chain record of a results folder, for the tools that read results.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterable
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


def _load(path: Path) -> dict[str, Any]:
    """The manifest object of ``path``; :class:`DataFormatError` (naming the file and the way out) when it
    is not JSON holding a ``chain`` object (e.g. a file cut short by a full disk)."""
    from .io import read_input_text

    try:
        data = json.loads(read_input_text(path, "manifest"))
    except DataFormatError as exc:  # a FIFO, a device, a huge file, not UTF-8: named as the others are
        problem = str(exc).removeprefix(f"{path}: ")
    except ValueError as exc:
        where = f" at line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else ""
        problem = f"not JSON{where}"
    else:
        if isinstance(data, dict) and isinstance(data.get("chain"), dict):
            return data
        problem = "no 'chain' object"
    raise DataFormatError(
        f"{path}: unreadable manifest ({problem}), so the results beside it cannot be matched to a chain; "
        "use --overwrite to replace them or --name for a new run name"
    )


def write_manifest(
    results_dir: str | os.PathLike,
    chain: dict[str, Any],
    overwrite: bool = False,
    rerun: Iterable[str] | None = None,
) -> Path:
    """Write ``<results_dir>/manifest.json``: the chain (names, weights with sha256, options) and versions.

    An existing manifest describing another chain means the folder holds another run's results: that is an
    error unless ``overwrite`` (which reruns every sequence anyway). So is a manifest that does not parse,
    and results files without any manifest (their chain is unknown). With ``overwrite``, the results files
    already in the folder are recorded as *stale* (``"stale"``: sequence names) until they are rewritten
    (:func:`mark_rewritten`): all of them when the folder held another chain (or an unreadable manifest),
    else those of the sequences in ``rerun`` (all when ``None``). An interrupted overwrite thus never
    leaves the old chain's files counted as this chain's. Without ``overwrite`` the stale list of the
    existing manifest is kept.

    Raises:
        InputContractError: the folder holds results of a different chain, or results without a manifest.
        DataFormatError: the existing manifest does not parse (names the file and the way out).
    """
    from .io import atomic_write_json
    from .results import list_result_sequences

    results_dir = Path(results_dir)
    path = results_dir / MANIFEST_NAME
    stale: set[str] = set()
    # precision_record names this machine's CPU: the same chain run on another CPU is the same chain
    new = comparable_chain(json.loads(json.dumps(chain)))
    if overwrite:
        existing = set(list_result_sequences(results_dir)) if results_dir.is_dir() else set()
        try:
            data = _load(path) if path.exists() else None
        except DataFormatError:
            data = None
        if data is not None and comparable_chain(data["chain"]) == new:
            stale = set(_stale_list(data)) | (existing if rerun is None else existing & set(rerun))
        else:
            stale = existing
    elif path.exists():
        data = _load(path)
        old = comparable_chain(data["chain"])
        if old != new:
            diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            raise InputContractError(
                f"{path}: these results come from another chain (differs in {', '.join(diff)}); "
                "use --name for a new run name or --overwrite to replace them"
            )
        stale = set(_stale_list(data))
    elif results_dir.is_dir() and list_result_sequences(results_dir):
        raise InputContractError(
            f"{results_dir}: holds results without a {MANIFEST_NAME} (of another chain or toolkit); "
            "use --name for a new run name or --overwrite to replace them"
        )
    manifest: dict[str, Any] = {
        "chain": chain,
        "software": software_versions(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    if stale:
        manifest["stale"] = sorted(stale)
    return atomic_write_json(path, manifest)


def _stale_list(data: dict[str, Any]) -> list[str]:
    stale = data.get("stale", [])
    return [s for s in stale if isinstance(s, str)] if isinstance(stale, list) else []


def stale_sequences(results_dir: str | os.PathLike) -> set[str]:
    """Sequences whose results files in ``results_dir`` an interrupted ``--overwrite`` has not rewritten
    yet (they belong to the chain run before): not complete for the resume, whatever their rows."""
    path = Path(results_dir) / MANIFEST_NAME
    return set(_stale_list(_load(path))) if path.exists() else set()


def mark_rewritten(results_dir: str | os.PathLike, name: str) -> None:
    """Take sequence ``name`` off the manifest's stale list (its results file was just rewritten)."""
    from .io import atomic_write_json

    path = Path(results_dir) / MANIFEST_NAME
    data = _load(path)
    stale = _stale_list(data)
    if name in stale:
        stale.remove(name)
        if stale:
            data["stale"] = stale
        else:
            data.pop("stale", None)
        atomic_write_json(path, data)


def read_manifest(results_dir: str | os.PathLike) -> dict[str, Any] | None:
    """The chain record (``manifest["chain"]``, see :func:`describe_run`) of ``<results_dir>/manifest.json``;
    ``None`` when the folder has no manifest (results written by other toolkits).

    Raises:
        DataFormatError: a manifest that is not JSON or holds no ``chain`` object (names the file).
    """
    path = Path(results_dir) / MANIFEST_NAME
    if not path.is_file():
        return None
    return _load(path)["chain"]
