"""Shared fixtures: the ../shared folder (official checkpoints, specs) and a private NIGHTTRACK_HOME."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("NIGHTTRACK_SHARED", REPO.parent / "shared"))


@pytest.fixture(autouse=True)
def _one_thread_and_private_home(tmp_path_factory, monkeypatch):
    """Tests never touch the user's cache and run with one torch thread (2-core CI)."""
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path_factory.getbasetemp() / "nighttrack_home"))
    torch.set_num_threads(1)


@pytest.fixture
def shared_dir() -> Path:
    return SHARED


def shared_file(*parts: str) -> Path:
    """A file from ../shared, or skip the test when it is not on this machine."""
    path = SHARED.joinpath(*parts)
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path
