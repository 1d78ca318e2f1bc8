"""``torch.compile`` on first use, with the eager function as the fallback.

Inference-only speed-ups (fused LayerNorms, frozen and prepacked weights) must never turn into a failure
for a user without a C++ compiler or on an unsupported backend: :class:`LazyCompiled` compiles on its
first call, and if compiling or running the compiled code raises, it logs one warning and uses the
eager function from then on. The maths is the same either way.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import torch
import torch._inductor.config

log = logging.getLogger(__name__)


class LazyCompiled:
    """``fn`` compiled with ``torch.compile(fn, dynamic=False)`` at its first call.

    Args:
        fn: a function or an ``nn.Module`` (inference only when ``options`` freeze the weights).
        options: inductor configuration patched in around every call (so around every compilation),
            e.g. ``{"freezing": True}``: weights become constants of the compiled graph (call
            :meth:`reset` after changing them; :class:`WeightsWatch` tells). Patched in rather than
            passed as ``torch.compile(options=...)``: with torch 2.13 on CPU, ``options={"freezing":
            True}`` compiles a bf16 network into NaNs, the patched configuration does not.
        name: for the log message.
        detach: pass tensor arguments detached (for functions used without autograd): the compiled code
            then guards on their shapes, not on the identities of the Parameters it is given.
    """

    def __init__(
        self,
        fn: Callable,
        options: dict[str, Any] | None = None,
        name: str | None = None,
        detach: bool = False,
    ):
        self.fn = fn
        self.detach = detach
        self.options = dict(options or {})
        self.name = name or getattr(fn, "__name__", type(fn).__name__)
        self.compiled: Callable | None = None
        self.failed = False

    def reset(self) -> None:
        """Forget the compiled code (the next call compiles again).

        Frozen weights are constants that dynamo's guards do not check, so the caches of every compiled
        function are cleared (``torch.compiler.reset``); this is meant for rare events (new weights).
        """
        self.compiled = None
        torch.compiler.reset()

    def __call__(self, *args: Any) -> Any:
        if self.detach:
            args = tuple(a.detach() if isinstance(a, torch.Tensor) else a for a in args)
        if self.failed:
            return self.fn(*args)
        if self.compiled is None:
            self.compiled = torch.compile(self.fn, dynamic=False)
        try:
            with torch._inductor.config.patch(self.options):
                return self.compiled(*args)
        except Exception as exc:  # no C++ compiler, unsupported backend...: same maths, eagerly
            log.warning("torch.compile of %s failed (%s); running it eagerly", self.name, exc)
            self.failed = True
            return self.fn(*args)


class WeightsWatch:
    """Notices in-place changes of a module's parameters and buffers (``load_state_dict``, optimiser steps).

    ``changed()`` is True once after any of them changed since the last call (tensor version counters and
    identities, no data comparison: O(number of tensors)).
    """

    def __init__(self, module: torch.nn.Module):
        self.module = module
        self.state = self._state()

    def _state(self) -> tuple:
        tensors = list(self.module.parameters()) + list(self.module.buffers())
        # inference tensors (made under inference_mode) have no version counter; they cannot change outside it
        return tuple((id(t), -1 if t.is_inference() else t._version) for t in tensors)

    def changed(self) -> bool:
        now = self._state()
        if now == self.state:
            return False
        self.state = now
        return True
