"""Training utilities shared by the enhancer, denoiser and tracker trainers.

* Reproducibility: :func:`rng_state` / :func:`set_rng_state` (Python, NumPy, torch CPU and CUDA
  generators) so that a resumed run continues with the same random stream (seeding itself,
  ``seed_everything``, is in :mod:`nighttrack.inference` with ``autocast``: inference uses them too).
* Checkpoints: one layout for every trainer, ``<out>/checkpoint.pt`` (:func:`checkpoint_path`).
  :func:`save_training_state` writes model, optimiser, scheduler, RNG states, step, the data sampler's
  generator and the run's configuration atomically; :func:`load_training_state` reads them back with
  ``weights_only=True`` (RNG states are stored as tensors and plain lists for that reason), also from
  the layout the trainers wrote before (:func:`find_checkpoint` finds those files).
* :class:`CSVLog`: one row per logged step, appended and flushed, so a killed run keeps its log; on resume
  rows after the checkpoint's step are dropped so the log has no duplicates.
* Vocabulary: the hyperparameters every trainer shares have one name each (``steps``, ``batch_size``,
  ``lr``, ``seed``, ``checkpoint_every``, ``log_every``, ``max_steps``); :data:`RENAMED_HYPERPARAMETERS`
  maps the names some trainers used before, and :func:`rename_hyperparameters` reads a preset or a
  checkpoint's configuration written with them. :func:`stop_step` is where ``max_steps`` ends a call.
* Distributed: :func:`init_distributed` reads the ``torchrun`` environment (``RANK``, ``WORLD_SIZE``,
  ``LOCAL_RANK``) and starts the process group (gloo on CPU, nccl on CUDA).
"""

from __future__ import annotations

import csv
import io
import logging
import os
import random
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .errors import CheckpointError, ConfigError, NightTrackError
from .io import atomic_write_bytes
from .weights import load_state_dict_file

log = logging.getLogger(__name__)


def rng_state() -> dict[str, Any]:
    """Every global RNG state, in a form ``torch.load(weights_only=True)`` accepts."""
    py = random.getstate()
    np_state = np.random.get_state()
    state: dict[str, Any] = {
        "python": [py[0], list(py[1]), py[2]],
        "numpy": [
            np_state[0],
            torch.from_numpy(np_state[1].astype(np.int64)),
            int(np_state[2]),
            int(np_state[3]),
            float(np_state[4]),
        ],
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: Mapping[str, Any]) -> None:
    """Restore what :func:`rng_state` captured."""
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
    n = state["numpy"]
    np.random.set_state((n[0], n[1].numpy().astype(np.uint32), n[2], n[3], n[4]))
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def generator_state(gen: torch.Generator | np.random.Generator) -> Any:
    """State of a private generator (torch or NumPy) for a checkpoint."""
    if isinstance(gen, torch.Generator):
        return gen.get_state()
    return gen.bit_generator.state


def set_generator_state(gen: torch.Generator | np.random.Generator, state: Any) -> None:
    """Restore a private generator's state."""
    if isinstance(gen, torch.Generator):
        gen.set_state(state)
    else:
        gen.bit_generator.state = state


#: File name of the resumable checkpoint in a training run's output folder, for every trainer.
CHECKPOINT = "checkpoint.pt"
#: Where earlier versions of the trainers wrote it (the enhancer trainer, the denoiser trainer); resumed too.
LEGACY_CHECKPOINTS = ("last.pt", "checkpoints/last.pt")
#: Version of the checkpoint layout (the ``"format"`` key); a checkpoint without it is an earlier layout.
CHECKPOINT_FORMAT = 2
#: The keys of a checkpoint (every trainer writes all of them; ``None`` where a trainer has no such part).
CHECKPOINT_KEYS = ("format", "step", "model", "optimizer", "scheduler", "rng", "data_rng", "config", "extra")


#: Hyperparameter names of earlier versions -> the one name every trainer uses now. A preset, an
#: override or a checkpoint's configuration with an old name still loads (translated, with a warning).
RENAMED_HYPERPARAMETERS = {"iters": "steps", "ckpt_every": "checkpoint_every"}
#: Log columns of earlier versions -> today's (a resumed run's ``log.csv`` keeps its old rows' values).
RENAMED_LOG_FIELDS = {"sec_per_iter": "sec_per_step"}


def rename_hyperparameters(values: Mapping[str, Any], source: str, warn: bool = True) -> dict[str, Any]:
    """``values`` with the old names of :data:`RENAMED_HYPERPARAMETERS` replaced by today's.

    Args:
        values: a preset block, overrides or a checkpoint's configuration.
        source: where they come from, first in messages (file and block, or ``"overrides"``).
        warn: log a warning naming each old name (a file the user can update; not for checkpoints).

    Raises:
        ConfigError: a value given under both its old and its new name.
    """
    out = dict(values)
    for old, new in RENAMED_HYPERPARAMETERS.items():
        if old not in out:
            continue
        if new in out:
            raise ConfigError(f"{source}: '{old}' is the old name of '{new}'; give only '{new}'")
        if warn:
            log.warning("%s: '%s' is now called '%s'", source, old, new)
        out[new] = out.pop(old)
    return out


def stop_step(start: int, total: int, max_steps: int | None = None) -> int:
    """The step a call of a trainer stops at: ``total``, or ``max_steps`` steps after ``start`` (the
    step it resumed at) when that comes first; the run stays resumable from there."""
    if max_steps is None:
        return total
    if max_steps < 1:
        raise ConfigError(f"max_steps: expected >= 1, got {max_steps}")
    return min(total, start + int(max_steps))


def checkpoint_path(out: str | os.PathLike) -> Path:
    """Where a trainer writes the resumable checkpoint of the run in ``out``: ``out/checkpoint.pt``."""
    return Path(out) / CHECKPOINT


def find_checkpoint(out: str | os.PathLike) -> Path | None:
    """The checkpoint a run in ``out`` resumes from: ``out/checkpoint.pt``, else one of an earlier
    layout (``out/last.pt``, ``out/checkpoints/last.pt``), else ``None``."""
    for name in (CHECKPOINT, *LEGACY_CHECKPOINTS):
        if (Path(out) / name).is_file():
            return Path(out) / name
    return None


def save_training_state(
    path: str | os.PathLike,
    step: int,
    model: torch.nn.Module,
    optimizer: torch.optim.Optimizer | None = None,
    scheduler: Any = None,
    *,
    config: Mapping[str, Any] | None = None,
    data_rng: Any = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write a resumable checkpoint atomically (a killed run never leaves a half-written file).

    The layout is the same for every trainer (:data:`CHECKPOINT_KEYS`): ``step`` (optimiser steps done),
    ``model``, ``optimizer`` and ``scheduler`` state_dicts, ``rng`` (the global generators),
    ``data_rng`` (the data sampler's private generator state(s), e.g. one per rank), ``config`` (the
    run's hyperparameters as plain data, checked on resume) and ``extra`` (anything else). Everything is
    tensors and plain containers, so :func:`load_training_state` reads it with ``weights_only=True``.
    """
    state = {
        "format": CHECKPOINT_FORMAT,
        "step": int(step),
        "model": _unwrap_model(model).state_dict(),
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "scheduler": scheduler.state_dict() if scheduler is not None else None,
        "rng": rng_state(),
        "data_rng": data_rng,
        "config": dict(config) if config is not None else None,
        "extra": dict(extra or {}),
    }
    buf = io.BytesIO()
    torch.save(state, buf)
    return atomic_write_bytes(path, buf.getvalue())


def read_training_state(path: str | os.PathLike) -> dict[str, Any]:
    """A checkpoint's contents in the current layout (:data:`CHECKPOINT_KEYS`), read with
    ``weights_only=True``; an earlier layout is translated: its ``extra`` held the data generator
    (``data_rng`` of the enhancer trainer, ``sampler`` of the tracker trainer) and the configuration
    (``config`` of the enhancer trainer; ``preset`` and ``model`` of the denoiser trainer).

    Raises:
        CheckpointError: unreadable, or not a training checkpoint (no ``model`` or ``step``).
    """
    try:
        state = load_state_dict_file(path)  # the one checkpoint reader: file checks, weights_only=True
    except NightTrackError as exc:
        cause = exc.__cause__ or exc
        reason = (str(cause).strip().splitlines() or [type(cause).__name__])[0].removeprefix(f"{path}: ")
        raise CheckpointError(f"{path}: not a readable training checkpoint ({reason})") from exc
    if not isinstance(state, dict) or "model" not in state or "step" not in state:
        raise CheckpointError(f"{path}: not a nighttrack training checkpoint (no 'model'/'step')")
    if state.get("format", 1) > CHECKPOINT_FORMAT:
        raise CheckpointError(
            f"{path}: checkpoint format {state['format']} is newer than this nighttrack reads "
            f"({CHECKPOINT_FORMAT}); upgrade nighttrack"
        )
    if "format" not in state:  # the first layout: everything but the model state in "extra"
        extra = dict(state.get("extra") or {})
        data_rng = extra.pop("data_rng", None)
        if "sampler" in extra:
            data_rng = extra.pop("sampler")
        config = extra.pop("config", None)
        if config is None and ("preset" in extra or "model" in extra):
            config = {k: extra.pop(k) for k in ("preset", "model") if k in extra}
        state = {**state, "data_rng": data_rng, "config": config, "extra": extra}
    out = {key: state.get(key) for key in CHECKPOINT_KEYS} | {"extra": dict(state.get("extra") or {})}
    out["config"] = _renamed_config(out["config"], f"{path}: config")
    return out


def _renamed_config(config: Any, source: str) -> Any:
    """A checkpoint's configuration in today's names: its top level and its nested blocks (``train``,
    ``preset``) may hold hyperparameters under old names (:data:`RENAMED_HYPERPARAMETERS`)."""
    if not isinstance(config, Mapping):
        return config
    config = rename_hyperparameters(config, source, warn=False)
    for key, value in config.items():
        if isinstance(value, Mapping):
            config[key] = rename_hyperparameters(value, f"{source}.{key}", warn=False)
    return config


def load_training_state(
    path: str | os.PathLike,
    model: torch.nn.Module,
    optimizer: torch.optim.Optimizer | None = None,
    scheduler: Any = None,
    restore_rng: bool = True,
) -> dict[str, Any]:
    """Restore a checkpoint (current or earlier layout, :func:`read_training_state`) into ``model``
    (strict), ``optimizer``, ``scheduler`` and the global generators.

    Returns:
        ``{"step", "config", "data_rng", "extra"}``: what the trainer restores itself.
    """
    state = read_training_state(path)
    _unwrap_model(model).load_state_dict(state["model"], strict=True)
    if optimizer is not None and state.get("optimizer") is not None:
        optimizer.load_state_dict(state["optimizer"])
    if scheduler is not None and state.get("scheduler") is not None:
        scheduler.load_state_dict(state["scheduler"])
    if restore_rng and state.get("rng") is not None:
        set_rng_state(state["rng"])
    return {
        "step": int(state["step"]),
        "config": state["config"],
        "data_rng": state["data_rng"],
        "extra": state["extra"],
    }


def _unwrap_model(model: torch.nn.Module) -> torch.nn.Module:
    """The module inside DDP / torch.compile wrappers."""
    while True:
        if hasattr(model, "module") and isinstance(model.module, torch.nn.Module):
            model = model.module
        elif hasattr(model, "_orig_mod"):
            model = model._orig_mod
        else:
            return model


class CSVLog:
    """Append-only CSV log, flushed every row.

    Args:
        path: the CSV file.
        fields: column names; the first must be ``"step"``.
        resume_step: when resuming, rows with ``step > resume_step`` are dropped first (they belong to
            iterations that the checkpoint does not hold and will be redone).
    """

    def __init__(self, path: str | os.PathLike, fields: Iterable[str], resume_step: int | None = None):
        self.path = Path(path)
        self.fields = list(fields)
        if self.fields[0] != "step":
            raise ValueError("CSVLog: the first field must be 'step'")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if resume_step is not None and self.path.exists():
            with open(self.path, newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(float(r["step"])) <= resume_step]
            with open(self.path, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=self.fields)
                w.writeheader()
                old = {new: old for old, new in RENAMED_LOG_FIELDS.items()}
                w.writerows({k: r.get(k, r.get(old.get(k, ""), "")) for k in self.fields} for r in rows)
        elif not self.path.exists() or resume_step is None:
            with open(self.path, "w", newline="") as f:
                csv.DictWriter(f, fieldnames=self.fields).writeheader()

    def write(self, **row: Any) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.fields).writerow(
                {k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()}
            )


def cosine_with_warmup(
    step: int, total: int, base_lr: float, min_lr: float = 0.0, warmup: int = 0, flat: int = 0
) -> float:
    """Learning rate at ``step``: linear warm-up, a flat period at ``base_lr``, then cosine to ``min_lr``.

    The periods always cover ``total`` (unlike the official CGDenoiser config, whose periods stop early).
    """
    if warmup and step < warmup:
        return base_lr * (step + 1) / warmup
    start = max(warmup, flat)
    if step < start:
        return base_lr
    span = max(1, total - start)
    t = min(1.0, (step - start) / span)
    return min_lr + 0.5 * (base_lr - min_lr) * (1.0 + np.cos(np.pi * t))


@dataclass(frozen=True)
class DistInfo:
    """Rank, world size and local rank of this process (1 process: 0, 1, 0)."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def enabled(self) -> bool:
        return self.world_size > 1


def init_distributed(device: str = "cpu") -> DistInfo:
    """Start torch.distributed when launched by ``torchrun`` (env ``WORLD_SIZE`` > 1); else a no-op."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return DistInfo()
    import torch.distributed as dist

    if not dist.is_initialized():
        backend = "nccl" if str(device).startswith("cuda") else "gloo"
        dist.init_process_group(backend=backend)
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if str(device).startswith("cuda"):
        torch.cuda.set_device(local)
    return DistInfo(dist.get_rank(), dist.get_world_size(), local)


def cleanup_distributed() -> None:
    """Destroy the process group if one is running."""
    import torch.distributed as dist

    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()
