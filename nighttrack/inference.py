"""Seeding, which inference code uses (and the trainers too); the autocast of a precision is
:func:`nighttrack.precision.autocast`.

Running a chain imports this module, not the training utilities.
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
