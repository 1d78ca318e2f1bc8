"""int8 copies of an export folder's files: ONNX Runtime static quantization, calibrated on the crops the
chain really sees.

Calibration: the torch fp32 tracker of the exported chain runs on calibration sequences (a tracking
split chosen for it, never a held-out one: the caller checks), re-initialised on the ground truth every
``stride`` frames and then tracking ``track_frames`` frames; every call of each network is recorded (the
enhancer's input is the raw crop, the denoiser's the enhanced crop, the tracker's the crops after both
stages, the track branch's kernels the template branch's features), up to ``crops`` per network and
input size. The same recording on the *validation* sequences (disjoint from the calibration ones) gives
the crops on which each int8 file's output is compared with its fp32 file's (:func:`psnr_db`).

Quantization: QDQ format, weights int8 symmetric per output channel, activations uint8 per tensor
(MinMax ranges over the calibration crops), after ORT's model pre-processing (shape inference and graph
optimisation). Each ``<stem>.onnx`` gets ``<stem>.int8.onnx``; the manifest records, per network, the
files, their sha256 and the validation PSNR, and under ``quantization`` the settings and the calibration
data: its source, the sequences, the crops per network and the sha256 of the calibration arrays.
"""

from __future__ import annotations

import hashlib
import logging
import math
import shutil
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .errors import InputContractError
from .onnx_common import Network, example_inputs, recording, require_onnx, session, to_numpy

log = logging.getLogger(__name__)

#: Crops per network and input size used for calibration by default.
DEFAULT_CROPS = 32
#: Re-initialise on the ground truth every this many frames, then track this many (frames).
DEFAULT_STRIDE = 15
DEFAULT_TRACK_FRAMES = 3
#: The networks an export can quantize, by role.
ROLES = ("enhancer", "denoiser", "template", "track")
#: Intermediate outputs ORT keeps before folding them into the ranges (bounds the calibration memory).
MAX_INTERMEDIATE = 7


@dataclass
class Calibration:
    """Where the calibration and validation crops come from.

    Attributes:
        sequences: the calibration sequences (:class:`~nighttrack.types.TrackSequence`).
        val_sequences: validation sequences, disjoint from ``sequences`` (may be empty: no PSNR).
        crops: calibration crops per network and input size (validation: the same number at most).
        source: JSON-able description of the data (benchmark folder, name, seed, split role); the
            manifest records it beside the sequences and the digest.
        stride, track_frames: re-initialise every ``stride`` frames, then track ``track_frames`` frames.
        roles: the networks to quantize (``enhancer``, ``denoiser``, ``template``, ``track``); the others
            keep only their fp32 files and run in fp32 with ``--precision int8`` too.
    """

    sequences: list[Any]
    val_sequences: list[Any] = field(default_factory=list)
    crops: int = DEFAULT_CROPS
    source: dict[str, Any] = field(default_factory=dict)
    stride: int = DEFAULT_STRIDE
    track_frames: int = DEFAULT_TRACK_FRAMES
    roles: tuple[str, ...] = ROLES

    def __post_init__(self) -> None:
        unknown = sorted(set(self.roles) - set(ROLES))
        if unknown or not self.roles:
            raise InputContractError(
                f"--int8-networks: expected some of {', '.join(ROLES)}, got {', '.join(self.roles) or 'none'}"
            )
        if self.crops < 1:
            raise InputContractError(f"--calibration-crops: expected >= 1, got {self.crops}")
        if not self.sequences:
            raise InputContractError("calibration: no sequences to calibrate on")
        names = {s.name for s in self.sequences}
        shared = sorted(names & {s.name for s in self.val_sequences})
        if shared:
            raise InputContractError(f"calibration: validation sequences {shared} are also calibration ones")


def file_inputs(net: Network, call: tuple) -> list[np.ndarray]:
    """The flat float32 inputs of the network's file for one recorded call (CGD ``latent=sample``: the
    latents drawn by the network's own sampler)."""
    with torch.inference_mode():
        flat, _, _ = example_inputs(net, call)
    return [to_numpy(t) for t in flat]


def record_crops(
    tracker: Any, nets: list[Network], sequences: Iterable[Any], crops: int, stride: int, track_frames: int
) -> dict[str, dict[tuple[int, ...], list[list[np.ndarray]]]]:
    """The inputs each network really gets on ``sequences``: ``{net.key: {input shape: [flat inputs]}}``,
    up to ``crops`` per network and shape (see the module docstring)."""
    got: dict[str, dict[tuple[int, ...], list[list[np.ndarray]]]] = {n.key: {} for n in nets}

    def record(n: Network, args: tuple) -> None:
        per = got[n.key].setdefault(tuple(args[0].shape), [])
        if len(per) < crops:
            per.append(file_inputs(n, args))

    def full() -> bool:
        return all(per and all(len(v) >= crops for v in per.values()) for per in got.values())

    with recording(nets, record), torch.inference_mode():
        for seq in sequences:
            gt = np.asarray(seq.groundtruth, dtype=float)
            for start in range(0, max(1, len(seq) - 1), max(1, stride)):
                box = gt[start]
                if not np.all(np.isfinite(box)) or box[2] <= 1 or box[3] <= 1:
                    continue
                tracker.init(seq.frame(start), tuple(float(v) for v in box))
                for i in range(start + 1, min(len(seq), start + 1 + track_frames)):
                    tracker.track(seq.frame(i))
                if full():
                    return got
    return got


def digest(crops: dict[str, dict[tuple[int, ...], list[list[np.ndarray]]]]) -> str:
    """sha256 over the calibration arrays (network key, shape, dtype, bytes, in recording order): it
    identifies the crops bit for bit (the same data, weights and torch thread count give the same)."""
    h = hashlib.sha256()
    for key in sorted(crops):
        for shape in sorted(crops[key]):
            for flat in crops[key][shape]:
                for a in flat:
                    h.update(f"{key}:{a.shape}:{a.dtype}".encode())
                    h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


class _Reader:
    """ORT's calibration data reader over a list of flat inputs."""

    def __init__(self, names: list[str], samples: list[list[np.ndarray]]):
        self._it = iter([dict(zip(names, flat)) for flat in samples])

    def get_next(self) -> dict[str, np.ndarray] | None:
        return next(self._it, None)

    def rewind(self) -> None:  # pragma: no cover - not used by MinMax
        pass


def quantize_file(src: Path, dst: Path, names: list[str], samples: list[list[np.ndarray]]) -> None:
    """Write ``dst``: ``src`` statically quantized (QDQ, per-channel int8 weights, uint8 activations)
    with ranges from ``samples`` (flat inputs in the order of ``names``)."""
    require_onnx("--quantize int8")
    from onnxruntime.quantization import (
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quant_pre_process,
        quantize_static,
    )

    work = Path(tempfile.mkdtemp(prefix=".quantize.", dir=dst.parent))
    try:
        pre = work / "pre.onnx"
        quant_pre_process(str(src), str(pre), skip_symbolic_shape=True)
        tmp = work / dst.name
        logging.disable(logging.WARNING)  # ORT logs a warning per 1-D weight it keeps per tensor (norms)
        quantize_static(
            str(pre),
            str(tmp),
            _Reader(names, samples),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=CalibrationMethod.MinMax,
            extra_options=_calibration_options(len(samples)),
        )
        tmp.replace(dst)
    finally:
        logging.disable(logging.NOTSET)
        shutil.rmtree(work, ignore_errors=True)


def _calibration_options(n: int) -> dict[str, Any]:
    """ORT's batching of the calibration outputs: at most :data:`MAX_INTERMEDIATE` kept, in batches that
    do not divide ``n`` (ORT 1.2x refuses a last batch left empty)."""
    size = next((k for k in range(MAX_INTERMEDIATE, 1, -1) if n % k), None)
    return {"CalibMaxIntermediateOutputs": size} if size and n > MAX_INTERMEDIATE else {}


def psnr_db(reference: list[np.ndarray], got: list[np.ndarray]) -> float:
    """PSNR (dB) of ``got`` against ``reference`` over every output: peak = max |reference| (1 for images
    in [0, 1]; the features' and scores' own range for the tracker's branches), MSE pooled."""
    peak = max([float(np.max(np.abs(r))) for r in reference if r.size] + [1e-12])
    sq = sum(float(np.sum((g.astype(np.float64) - r) ** 2)) for g, r in zip(got, reference))
    n = sum(r.size for r in reference)
    mse = sq / max(1, n)
    return math.inf if mse == 0 else 10.0 * math.log10(peak**2 / mse)


def quantize_export(
    manifest: dict[str, Any], folder: Path, tracker: Any, nets: list[Network], calibration: Calibration
) -> dict[str, Any]:
    """Add int8 files for every exported network of ``manifest`` (in place; returns it).

    ``tracker`` is the torch fp32 tracker the files were exported from and ``nets`` its networks.
    """
    from .weights import sha256_file

    tic = time.perf_counter()
    c = calibration
    calib = record_crops(tracker, nets, c.sequences, c.crops, c.stride, c.track_frames)
    val = record_crops(tracker, nets, c.val_sequences, c.crops, c.stride, c.track_frames)
    by_key = {n.key: n for n in nets}
    for entry in manifest["networks"]:
        key = f"{entry['role']}-{entry['name']}"
        if key not in by_key or entry["role"] not in c.roles:
            continue
        files, scores = [], []
        for f in entry["files"]:
            names = [i["name"] for i in f["inputs"]]
            shape = tuple(int(s) if not isinstance(s, str) else -1 for s in f["inputs"][0]["shape"])
            samples = _matching(calib[key], shape)
            if not samples:
                raise InputContractError(
                    f"calibration: {key} never got an input of shape {shape} on the calibration sequences"
                )
            stem = f["file"][: -len(".onnx")]
            dst = folder / f"{stem}.int8.onnx"
            quantize_file(folder / f["file"], dst, names, samples)
            record: dict[str, Any] = {
                "file": dst.name,
                "source": f["file"],
                "sha256": sha256_file(dst),
                "calibration_crops": len(samples),
            }
            held = _matching(val.get(key, {}), shape)
            if held:
                s32, s8 = session(folder / f["file"], 1), session(dst, 1)
                ref = [s32.run(None, dict(zip(names, flat))) for flat in held]
                got = [s8.run(None, dict(zip(names, flat))) for flat in held]
                record["val_psnr_db"] = psnr_db([a for r in ref for a in r], [a for g in got for a in g])
                record["val_crops"] = len(held)
                scores.append(record["val_psnr_db"])
            files.append(record)
        entry["int8"] = {"files": files, "keep": True}
        if scores:
            entry["int8"]["val_psnr_db"] = min(scores)
    manifest["quantization"] = {
        "precision": "int8",
        "format": "QDQ",
        "weights": "int8, symmetric, per output channel",
        "activations": "uint8, per tensor",
        "method": "MinMax",
        "networks": list(c.roles),
        "calibration": {
            **c.source,
            "sequences": [s.name for s in c.sequences],
            "stride": c.stride,
            "track_frames": c.track_frames,
            "crops_per_input": c.crops,
            "crops": {k: sum(len(v) for v in per.values()) for k, per in calib.items()},
            "sha256": digest(calib),
        },
        "validation": {
            "sequences": [s.name for s in c.val_sequences],
            "crops": {k: sum(len(v) for v in per.values()) for k, per in val.items()},
        },
        "seconds": round(time.perf_counter() - tic, 3),
    }
    return manifest


def _matching(per: dict[tuple[int, ...], list], shape: tuple[int, ...]) -> list:
    """The recorded inputs whose shape matches the file's (``-1``: a free axis of a dynamic file)."""
    out = []
    for got, samples in per.items():
        if len(got) == len(shape) and all(s in (-1, g) for s, g in zip(shape, got)):
            out += samples
    return out
