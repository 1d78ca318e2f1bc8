"""Backends: what computes a chain's networks. One row per backend, behind one interface.

A backend builds the tracker of a :class:`~nighttrack.pipeline.RunSpec` (its crops, maths and stage code
are always nighttrack's own, in Python) and says which precisions it runs. ``torch`` is the default;
``onnxruntime`` (:class:`nighttrack.onnx_backend.OnnxRuntimeBackend`) runs the exported networks as ONNX
Runtime sessions. Rows are loaded lazily (``"module:attribute"``), so the table imports nothing optional.
"""

from __future__ import annotations

import importlib
from typing import Any, Protocol

from .modes import check_mode


class Backend(Protocol):
    """What a backend provides."""

    #: The ``--backend`` name.
    name: str
    #: The precisions it runs (``RunSpec.precision`` values).
    precisions: tuple[str, ...]

    def check(self) -> None:
        """Raise a one-line error when the backend cannot run here (e.g. a missing package)."""

    def resolved_precision(self, spec: Any) -> str:
        """The precision that runs for ``spec``."""

    def build_tracker(self, spec: Any) -> Any:
        """The tracker of ``spec`` with its chain, its networks computed by this backend."""


#: name -> ``module:attribute`` of the backend object.
BACKENDS: dict[str, str] = {
    "torch": "nighttrack.backends:TORCH",
    "onnxruntime": "nighttrack.onnx_backend:ONNXRUNTIME",
}


class TorchBackend:
    """The torch networks as built (eager, ``torch.compile`` or the stages' own kernels)."""

    name = "torch"
    precisions = ("auto", "fp32", "bf16", "fp16")

    def check(self) -> None:
        return None

    def resolved_precision(self, spec: Any) -> str:
        from .precision import resolve_precision

        return resolve_precision(spec.precision, spec.device)

    def build_tracker(self, spec: Any) -> Any:
        return spec.build_tracker()


TORCH = TorchBackend()


def get_backend(name: str) -> Backend:
    """The backend named ``name``; a one-line :class:`InputContractError` for an unknown name."""
    check_mode("backend", name, BACKENDS)
    module, attr = BACKENDS[name].split(":")
    return getattr(importlib.import_module(module), attr)


def check_backend(name: str) -> None:
    """:class:`InputContractError` for an unknown backend name; the backend's own error when it cannot run."""
    get_backend(name).check()
