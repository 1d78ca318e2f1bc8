"""Helpers that inference code uses (and the trainers too): seeding and the autocast of a precision.

They lived in :mod:`nighttrack.training`; the runner and the stages import them from here, so that
running a chain does not import the training utilities.
"""

from __future__ import annotations

import random

import numpy as np
import torch


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (all devices)."""
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


def autocast(device: torch.device | str, precision: str):
    """Autocast context for ``precision`` in auto / fp32 / bf16 / fp16 (fp16 on CUDA only).

    ``auto`` is resolved by :func:`nighttrack.precision.resolve_precision` (bf16 only on CPUs with native
    bf16 units, fp32 elsewhere on the CPU).
    """
    from .precision import autocast as precision_autocast

    return precision_autocast(device, precision, cpu_fp16=False)
