"""The digest of the weights a module actually holds, for manifests and export caches.

Its own small module because both the run description (:mod:`nighttrack.pipeline`) and the ONNX backend
(:mod:`nighttrack.onnx_backend`) record it, and the pipeline builds the ONNX backend: a digest kept in
either of them would make the two import each other.
"""

from __future__ import annotations

import hashlib
from typing import Any


def state_digest(module: Any) -> str | None:
    """sha256 over a module's state_dict (keys, dtypes, shapes, bytes), or ``None`` without parameters.

    It identifies the weights actually loaded, however they were resolved (path, registered name,
    bundled default).
    """
    import torch  # here, not at the top: the pipeline imports this module and keeps the CLI light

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
