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


#: Filled by :func:`pytest_collection_finish`: how many tests this run collected, and whether the run
#: is the whole suite (no file, keyword, mark or deselection filter), so that tests/core/test_docs.py
#: can compare the README's test count with the real one.
COLLECTED: dict[str, object] = {"count": None, "whole_suite": False}


def _is_whole_suite(config) -> bool:
    opt = config.option
    if getattr(opt, "keyword", "") or getattr(opt, "markexpr", "") or getattr(opt, "deselect", None):
        return False
    if getattr(opt, "lf", False) or getattr(opt, "last_failed", False):
        return False
    roots = {REPO.resolve(), (REPO / "tests").resolve()}
    args = [a for a in config.args if not a.startswith("-")] or [str(REPO / "tests")]
    return all(Path(config.invocation_params.dir, a).resolve() in roots for a in args)


def pytest_collection_finish(session) -> None:
    COLLECTED["count"] = len(session.items)
    COLLECTED["whole_suite"] = _is_whole_suite(session.config)
