"""The ``onnxruntime`` backend: a chain's networks exported to ONNX and run by ONNX Runtime.

:data:`ONNXRUNTIME` is its row in :mod:`nighttrack.backends`. This module is also the public ONNX API in
one import: export (:mod:`nighttrack.onnx_export`), int8 quantization (:mod:`nighttrack.onnx_quantize`),
the ORT runtime (:mod:`nighttrack.ort_runtime`) and what they share (:mod:`nighttrack.onnx_common`).

Precisions: ``fp32`` runs the exported files (ORT vs torch within :data:`TOLERANCE`); ``int8`` runs
their quantized copies (QDQ, per-channel weights) of a folder exported with ``--quantize int8``, for the
networks its manifest keeps in int8, and needs ``--onnx-dir``. ``auto``, ``bf16`` and ``fp16`` run fp32
(the graphs are exported in fp32).
"""

from __future__ import annotations

from typing import Any

from .onnx_common import (
    DEFAULT_OPSET,
    FORMAT,
    INSTALL_HINT,
    MANIFEST,
    ONNX_PRECISIONS,
    TOLERANCE,
    Network,
    NotExportableError,
    ParityError,
    chain_stages,
    flatten,
    networks_of,
    read_manifest,
    require_onnx,
    stage_reason,
    stage_role,
    unflatten,
)
from .onnx_export import (
    cache_key,
    cache_root,
    cached_export,
    capture_calls,
    crop_sizes,
    export_chain,
    export_network,
    format_manifest,
    real_frame,
)
from .ort_runtime import (
    OrtModule,
    OrtNetwork,
    OrtStageNet,
    OrtTrackerNet,
    attach,
    attach_stage,
    attach_tracker_net,
    build_tracker,
)

__all__ = [
    "DEFAULT_OPSET", "FORMAT", "INSTALL_HINT", "MANIFEST", "ONNXRUNTIME", "ONNX_PRECISIONS", "TOLERANCE",
    "Network", "NotExportableError", "OnnxRuntimeBackend", "OrtModule", "OrtNetwork", "OrtStageNet",
    "OrtTrackerNet", "ParityError", "attach", "attach_stage", "attach_tracker_net", "build_tracker",
    "cache_key", "cache_root", "cached_export", "capture_calls", "chain_stages", "check_backend",
    "crop_sizes", "export_chain", "export_network", "flatten", "format_manifest", "networks_of",
    "read_manifest", "real_frame", "require_onnx", "stage_reason", "stage_role", "unflatten",
]  # fmt: skip


class OnnxRuntimeBackend:
    """The exported networks as ONNX Runtime sessions (see the module docstring)."""

    name = "onnxruntime"
    precisions = ("auto", "fp32", "bf16", "fp16", "int8")

    def check(self) -> None:
        require_onnx()  # the one-line install hint without the packages

    def resolved_precision(self, spec: Any) -> str:
        return "int8" if spec.precision == "int8" else "fp32"

    def build_tracker(self, spec: Any) -> Any:
        return build_tracker(spec)


ONNXRUNTIME = OnnxRuntimeBackend()


def check_backend(backend: str) -> None:
    """:class:`~nighttrack.errors.InputContractError` for an unknown backend name; the missing-package
    error for ``onnxruntime`` (see :func:`nighttrack.backends.check_backend`)."""
    from .backends import check_backend as check

    check(backend)
