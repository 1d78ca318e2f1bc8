"""Zero-reference training of DCE++ and DarkLighter on a folder of dark images.

* Data: every image under ``images`` (recursively) is read once, converted to RGB, resized to
  ``image_size`` squared (the official loaders resize to a fixed square) and kept in memory; each step
  draws a batch of random ``crop_size`` crops with random horizontal flips from a private NumPy
  generator seeded by ``seed``.
* Optimiser: Adam with weight decay and gradient-norm clipping (official values in the presets).
* Checkpoints: ``<out>/checkpoint.pt`` every ``checkpoint_every`` steps, written atomically, holding model,
  optimiser, all RNG states and the data generator state: a resumed run continues bit-exactly.
* Log: ``<out>/log.csv`` (one row per ``log_every`` steps: total and unweighted loss parts, lr, seconds).
* Result: ``<out>/final.safetensors``, a plain state_dict with the official keys.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from nighttrack.config import from_mapping
from nighttrack.errors import ConfigError, InputContractError, MissingDataError
from nighttrack.inference import seed_everything
from nighttrack.io import IMAGE_EXTENSIONS, atomic_write_json, read_image
from nighttrack.training import (
    CSVLog,
    checkpoint_path,
    find_checkpoint,
    generator_state,
    load_training_state,
    save_training_state,
    set_generator_state,
    stop_step,
)
from nighttrack.weights import save_state_dict

from .darklighter import DarkLighterNet
from .dce import DCENet
from .losses import DarkLighterLoss, DarkLighterLossWeights, DCELoss, DCELossWeights
from .presets import load_preset

log = logging.getLogger(__name__)

MODELS = ("dce", "darklighter")
#: Unweighted loss parts logged for each model (the keys of the loss modules' ``parts``).
LOSS_PARTS = {"dce": ("tv", "spa", "col", "exp"), "darklighter": ("tv", "color", "cen", "noise")}


@dataclass(frozen=True)
class TrainConfig:
    """One training run (presets in presets/train.yaml).

    Attributes:
        model: ``dce`` or ``darklighter``.
        steps: optimiser steps in total.
        batch_size: crops per step.
        image_size: every image is resized to this square once, at load (pixels).
        crop_size: side of the random training crops (pixels, <= image_size).
        lr, weight_decay: Adam settings.
        grad_clip: max gradient L2 norm (``clip_grad_norm_``).
        scale_factor: DCE++ down-sampling during training (1 in the official code).
        seed: seeds the initial weights and the data generator.
        log_every, checkpoint_every: steps between log rows / checkpoints.
        loss: loss weights of the model (fields of DCELossWeights or DarkLighterLossWeights).
    """

    model: str = "dce"
    steps: int = 3000
    batch_size: int = 8
    image_size: int = 256
    crop_size: int = 128
    lr: float = 1e-4
    weight_decay: float = 1e-4
    grad_clip: float = 0.1
    scale_factor: int = 1
    seed: int = 0
    log_every: int = 10
    checkpoint_every: int = 100
    loss: dict[str, Any] = field(default_factory=dict)

    def validate(self) -> TrainConfig:
        if self.model not in MODELS:
            raise ConfigError(f"train model: expected one of {', '.join(MODELS)}, got {self.model!r}")
        for name in (
            "steps",
            "batch_size",
            "image_size",
            "crop_size",
            "scale_factor",
            "log_every",
            "checkpoint_every",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"train option '{name}': expected >= 1, got {getattr(self, name)}")
        if self.crop_size > self.image_size:
            raise ConfigError(f"crop_size {self.crop_size} is larger than image_size {self.image_size}")
        if self.model == "dce" and self.crop_size % self.scale_factor:
            raise ConfigError(
                f"crop_size {self.crop_size} must be a multiple of scale_factor {self.scale_factor}"
            )
        return self


def load_train_config(preset: str, **overrides: Any) -> TrainConfig:
    """Preset ``preset`` of presets/train.yaml with ``overrides`` (``None`` values are ignored)."""
    overrides = {k: v for k, v in overrides.items() if v is not None}
    return load_preset("train", preset, TrainConfig, overrides).validate()


def list_images(folder: str | Path) -> list[Path]:
    """Image files under ``folder`` (recursively), sorted; raises MissingDataError when none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MissingDataError(f"{folder}: training image folder not found")
    files = sorted(p for p in folder.rglob("*") if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file())
    if not files:
        raise MissingDataError(f"{folder}: no images ({', '.join(IMAGE_EXTENSIONS)}) found")
    return files


class CropSampler:
    """Random crops from images held in memory; all randomness from one seeded NumPy generator.

    Args:
        files: image paths (read as BGR uint8, converted to RGB).
        image_size: each image is resized to image_size x image_size (cv2 INTER_AREA).
        crop_size: crop side in pixels.
        seed: seed of the generator (its state is saved in checkpoints).
    """

    def __init__(self, files: list[Path], image_size: int, crop_size: int, seed: int):
        import cv2

        self.images = np.stack(
            [
                cv2.resize(read_image(f), (image_size, image_size), interpolation=cv2.INTER_AREA)[:, :, ::-1]
                for f in files
            ]
        )
        self.crop_size = crop_size
        self.rng = np.random.default_rng(seed)

    def batch(self, size: int) -> torch.Tensor:
        """A size x 3 x crop x crop float RGB [0, 1] batch."""
        n, h, w, _ = self.images.shape
        c = self.crop_size
        idx = self.rng.integers(0, n, size)
        ys = self.rng.integers(0, h - c + 1, size)
        xs = self.rng.integers(0, w - c + 1, size)
        flips = self.rng.random(size) < 0.5
        crops = []
        for i, y, x, f in zip(idx, ys, xs, flips):
            crop = self.images[i, y : y + c, x : x + c]
            crops.append(crop[:, ::-1] if f else crop)
        arr = np.ascontiguousarray(np.stack(crops).transpose(0, 3, 1, 2))
        return torch.from_numpy(arr).float().div_(255.0)


def build_model(cfg: TrainConfig) -> tuple[torch.nn.Module, torch.nn.Module]:
    """The network (seeded init) and its loss module for ``cfg``."""
    torch.manual_seed(cfg.seed)
    if cfg.model == "dce":
        weights = from_mapping(DCELossWeights, cfg.loss, "train loss (dce)", noun="option")
        return DCENet(cfg.scale_factor), DCELoss(weights)
    weights = from_mapping(DarkLighterLossWeights, cfg.loss, "train loss (darklighter)", noun="option")
    if weights.perc:
        raise ConfigError(
            "darklighter loss 'perc' needs VGG16 weights, which nighttrack does not have; set it to 0"
        )
    net = DarkLighterNet()
    gen = torch.Generator().manual_seed(cfg.seed)
    net.init_official(gen)
    return net, DarkLighterLoss(weights)


def _loss(model: torch.nn.Module, loss_fn: torch.nn.Module, x: torch.Tensor):
    if isinstance(model, DCENet):
        out, r = model(x)
        return loss_fn(out, x, r)
    out, gain, offset = model(x)
    return loss_fn(out.clamp(0.0, 1.0), x, gain, offset)


def train(
    cfg: TrainConfig,
    images: str | Path,
    out: str | Path,
    resume: bool = True,
    progress: bool = False,
    max_steps: int | None = None,
    device: str = "cpu",
) -> Path:
    """Train ``cfg.model`` on the images under ``images``; write checkpoints, log and weights to ``out``.

    Args:
        cfg: the run's configuration.
        images: folder of dark training images (any size, searched recursively).
        out: output folder (``checkpoint.pt``, ``log.csv``, ``config.json``, ``final.safetensors``).
        resume: continue from ``out/checkpoint.pt`` (or an earlier layout's ``out/last.pt``) when it
            exists (its config must match ``cfg``, except ``steps``: with a constant learning rate, a
            run extended or cut short follows the same path).
        progress: show a tqdm progress bar.
        max_steps: stop after this many steps in this call (to split a run; resume continues it).
        device: where the network trains (``cpu``, ``cuda``, ``cuda:1``); the crops are drawn on the CPU.

    Returns:
        The path of ``final.safetensors`` (written when the run reaches ``cfg.steps``), else of
        ``checkpoint.pt``.
    """
    cfg = cfg.validate()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = list_images(images)
    seed_everything(cfg.seed)
    model, loss_fn = build_model(cfg)
    model, loss_fn = model.to(device), loss_fn.to(device)
    sampler = CropSampler(files, cfg.image_size, cfg.crop_size, cfg.seed)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    ckpt = checkpoint_path(out)
    found = find_checkpoint(out) if resume else None
    start = 0
    if found is not None:
        state = load_training_state(found, model, optimizer)
        saved = dict(state["config"] or {})
        now = dataclasses.asdict(cfg)
        saved.pop("steps", None), now.pop("steps")  # the lr is constant: the total does not change the path
        if saved and saved != now:
            raise InputContractError(
                f"{found}: written with another configuration; use a new --out or --no-resume"
            )
        set_generator_state(sampler.rng, state["data_rng"])
        start = state["step"]
        log.info("resuming %s at step %d", found, start)
    atomic_write_json(
        out / "config.json", {**dataclasses.asdict(cfg), "images": str(images), "num_images": len(files)}
    )
    fields = ["step", "loss", *LOSS_PARTS[cfg.model], "lr", "seconds"]
    csv = CSVLog(out / "log.csv", fields, resume_step=start if start else None)
    end = stop_step(start, cfg.steps, max_steps)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.steps, initial=start, desc=f"train {cfg.model}", unit="step")
    model.train()
    t0 = time.perf_counter()
    step = start
    for step in range(start, end):
        x = sampler.batch(cfg.batch_size).to(device)
        total, parts = _loss(model, loss_fn, x)
        if not torch.isfinite(total):
            raise InputContractError(
                f"step {step}: the loss is not finite ({float(total)}); check the images"
            )
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        optimizer.step()
        done = step + 1
        if done % cfg.log_every == 0 or done == end:
            csv.write(
                step=done,
                loss=float(total.detach()),
                **{k: float(v.detach()) for k, v in parts.items()},
                lr=cfg.lr,
                seconds=round(time.perf_counter() - t0, 3),
            )
        if done % cfg.checkpoint_every == 0 or done == end:
            save_training_state(ckpt, done, model, optimizer, config=dataclasses.asdict(cfg),
                                data_rng=generator_state(sampler.rng))  # fmt: skip
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(total.detach()):.4f}")
    if bar is not None:
        bar.close()
    if end >= cfg.steps:
        final = save_state_dict(model, out / "final.safetensors")
        atomic_write_json(
            out / "final.json", {"steps": cfg.steps, "model": cfg.model, "keys": len(model.state_dict())}
        )
        return final
    return ckpt
