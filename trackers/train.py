"""Train SiamRPN++ from scratch on sequence pairs (pysot's recipe, trackers.md §6), resumable and seeded.

``train(...)`` samples pairs (:mod:`.train_data`), labels anchors and computes pysot's losses
(:mod:`.targets`), and runs SGD with pysot's warm-up then log-decay learning rate per epoch, gradient
clipping and skipping of NaN / huge losses. Every ``checkpoint_every`` steps it writes
``checkpoint.pt`` atomically (model, optimiser, RNG states, the sampler's generator) and appends to
``log.csv``; a rerun with the same arguments resumes exactly where it stopped. bf16 autocast is an
option; DDP runs when launched by ``torchrun`` (gloo on CPU, one sampler stream per rank).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import torch

from nighttrack.config import from_mapping
from nighttrack.errors import ConfigError, UnknownNameError
from nighttrack.inference import seed_everything
from nighttrack.precision import autocast
from nighttrack.training import (
    CSVLog,
    checkpoint_path,
    cleanup_distributed,
    find_checkpoint,
    generator_state,
    init_distributed,
    load_training_state,
    save_training_state,
    set_generator_state,
    stop_step,
)
from nighttrack.types import TrackSequence
from nighttrack.weights import save_state_dict

from .factory import build_network
from .presets import load_variant, train_yaml
from .targets import anchor_target, rpn_losses, training_anchors
from .targets_ban import ban_losses, ban_points, point_target
from .targets_car import car_locations, car_losses, car_target
from .targets_gat import gat_locations, gat_losses, gat_target
from .train_data import PairSampler

log = logging.getLogger(__name__)

LOG_FIELDS = ["step", "epoch", "lr", "loss", "cls_loss", "loc_loss", "skipped", "pairs_per_s"]


@dataclass(frozen=True)
class TrainConfig:
    """pysot's TRAIN / DATASET / augmentation settings (defaults; ``presets/train.yaml`` overrides them)."""

    exemplar_size: int = 127
    search_size: int = 255
    output_size: int = 17  # (255 - 127) // 8 + 1 + base_size (0 for AlexNet, 8 -> 25 for MobileNetV2/R50)
    stride: int = 8
    epochs: int = 20
    batch_size: int = 16
    base_lr: float = 0.01
    end_lr: float = 0.0005
    warmup_epochs: int = 5
    warmup_start_lr: float = 0.005
    momentum: float = 0.9
    weight_decay: float = 0.0001
    grad_clip: float = 10.0
    cls_weight: float = 1.0
    loc_weight: float = 1.2
    cen_weight: float = 1.0
    thr_high: float = 0.6
    thr_low: float = 0.3
    pos_num: int = 16
    total_num: int = 64
    neg_num: int = 16
    neg: float = 0.05  # probability of a negative pair (AlexNet _16gpu)
    frame_range: int = 100  # positive pairs: search frame within +-frame_range of the template frame
    template_shift: float = 4.0
    template_scale: float = 0.05
    template_blur: float = 0.0
    template_color: float = 1.0
    search_shift: float = 64.0
    search_scale: float = 0.18
    search_blur: float = 0.2
    search_color: float = 1.0
    context_amount: float = 0.5
    pairs_per_epoch: int = 600000
    loss_skip: float = 10000.0  # a step with a loss above this (or NaN/Inf) is skipped, as in pysot


@cache
def _train_yaml() -> dict[str, Any]:
    return train_yaml()


def load_train_config(name: str = "siamrpnpp-cpu", overrides: dict[str, Any] | None = None) -> TrainConfig:
    """A named training configuration from ``presets/train.yaml`` plus typed overrides."""
    configs = _train_yaml()["configs"]
    if name not in configs:
        raise UnknownNameError("training config", name, configs)
    data = dict(configs[name])
    data.update(overrides or {})
    return from_mapping(TrainConfig, data, f"train.yaml:{name}")


def lr_at_epoch(cfg: TrainConfig, epoch: int) -> float:
    """pysot's schedule: geometric warm-up ``warmup_start_lr`` -> ``base_lr`` over ``warmup_epochs``,
    then log-spaced ``base_lr`` -> ``end_lr`` over the remaining epochs."""
    if epoch < cfg.warmup_epochs:
        mult = (cfg.base_lr / cfg.warmup_start_lr) ** (1.0 / cfg.warmup_epochs)
        return cfg.warmup_start_lr * mult**epoch
    rest = max(1, cfg.epochs - cfg.warmup_epochs)
    lrs = np.logspace(math.log10(cfg.base_lr), math.log10(cfg.end_lr), rest)
    return float(lrs[min(epoch - cfg.warmup_epochs, rest - 1)])


def _car_targets(boxes, negative, locations):
    label, ltrb = zip(*(car_target(locations, b, n) for b, n in zip(boxes, negative)))
    return torch.from_numpy(np.stack(label)), torch.from_numpy(np.stack(ltrb))


def _ban_targets(boxes, negative, points, cfg, rng):
    label, delta = zip(*(point_target(points, b, n, cfg, rng) for b, n in zip(boxes, negative)))
    return torch.from_numpy(np.stack(label)), torch.from_numpy(np.stack(delta))


def _gat_targets(boxes, negative, locations):
    label, ltrb, in_box = zip(*(gat_target(locations, b, n) for b, n in zip(boxes, negative)))
    return tuple(torch.from_numpy(np.stack(t)) for t in (label, ltrb, in_box))


def _targets(boxes, negative, anchors, cfg, rng):
    cls, delta, weight = zip(*(anchor_target(anchors, b, n, cfg, rng) for b, n in zip(boxes, negative)))
    return (
        torch.from_numpy(np.stack(cls)),
        torch.from_numpy(np.stack(delta)),
        torch.from_numpy(np.stack(weight)),
    )


def train(
    sequences: Seq[TrackSequence],
    out: str | Path,
    variant: str = "alex-narrow",
    preset: str = "siamrpnpp-cpu",
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
    precision: str = "fp32",
    device: str = "cpu",
    max_steps: int | None = None,
    checkpoint_every: int = 50,
    log_every: int = 10,
    half_weights: bool = True,
    family: str = "siamrpnpp",
    resume: bool = True,
    progress: bool = False,
) -> Path:
    """Train (or resume) a SiamRPN++ ``variant`` on ``sequences``; returns the final weights file.

    Writes into ``out``: ``checkpoint.pt`` (resumable), ``log.csv``, ``config.json`` and, at the end,
    ``model.safetensors`` (a plain state_dict with the official keys, fp16 if ``half_weights``).
    ``preset``: the training configuration in ``presets/train.yaml``, ``overrides`` fields of it.
    ``max_steps``: stop after that many steps in this call (the run stays resumable; the same call
    again continues it). ``resume``: continue from ``out/checkpoint.pt`` when it exists (``False``:
    start again). ``progress``: a tqdm progress bar. ``checkpoint_every``, ``log_every``: in steps.
    """
    from nighttrack.io import atomic_write_json
    from nighttrack.precision import precision_record

    cfg = load_train_config(preset, overrides)
    spec = load_variant(family, variant)
    p = spec.params
    base = getattr(p, "base_size", 8)  # SiamCAR: (255 - 127) // 8 + 1 + 8 = 25; SiamGAT: 4 (25 at 287)
    score = (cfg.search_size - cfg.exemplar_size) // cfg.stride + 1 + base
    if score != cfg.output_size:
        raise ConfigError(
            f"size not match: (search {cfg.search_size} - exemplar {cfg.exemplar_size}) // {cfg.stride}"
            f" + 1 + base_size {base} = {score}, but output_size is {cfg.output_size}"
        )
    dist = init_distributed(device)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seed_everything(seed + dist.rank)
    net = build_network(family, spec.model).to(device)
    model: torch.nn.Module = net
    if dist.enabled:
        model = torch.nn.parallel.DistributedDataParallel(net)
    opt = torch.optim.SGD(
        net.parameters(), lr=cfg.warmup_start_lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay
    )
    sampler = PairSampler(sequences, cfg, _train_yaml()["color_pca"], seed=seed + 1000 * dist.rank)
    is_gat = family == "siamgat"  # SiamGAT: its own labels, and the template boxes for its mask
    is_car = spec.model.head == "car" and not is_gat
    is_ban = spec.model.head == "multiban"
    if is_gat:
        locations = gat_locations(cfg.output_size, cfg.stride, p.offset)
    elif is_car:
        locations = car_locations(cfg.output_size, cfg.search_size, cfg.stride)
    elif is_ban:
        points = ban_points(cfg.output_size, cfg.search_size, cfg.stride)
    else:
        anchors = training_anchors(cfg.output_size, cfg.search_size, cfg.stride, p.ratios, p.scales)
    steps_per_epoch = max(1, cfg.pairs_per_epoch // (cfg.batch_size * dist.world_size))
    total = cfg.epochs * steps_per_epoch
    run_config = {"family": family, "variant": variant, "preset": preset, "seed": seed,
                  "precision": precision, "train": dataclasses.asdict(cfg)}  # fmt: skip
    ckpt = checkpoint_path(out)
    found = find_checkpoint(out) if resume else None
    start = 0
    if found is not None:
        state = load_training_state(found, net, opt)
        start = state["step"]
        set_generator_state(sampler.rng, state["data_rng"][dist.rank])
        log.info("resumed %s at step %d", found, start)
    if dist.is_main:
        atomic_write_json(
            out / "config.json",
            {
                "variant": variant,
                "preset": preset,
                "seed": seed,
                "precision": precision,
                "precision_record": precision_record(precision, device),  # what auto became, on what CPU
                "train": dataclasses.asdict(cfg),
                "sequences": len(sampler.sequences),
                "world_size": dist.world_size,
            },
        )
    csv = CSVLog(out / "log.csv", LOG_FIELDS, resume_step=start) if dist.is_main else None
    stop = stop_step(start, total, max_steps)
    bar = None
    if progress and dist.is_main:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=start, desc=f"train {family}", unit="step", dynamic_ncols=True)
    model.train()
    t0, seen, skipped = time.perf_counter(), 0, 0
    step = start
    for step in range(start, stop):
        epoch = step // steps_per_epoch
        lr = lr_at_epoch(cfg, epoch)
        for g in opt.param_groups:
            g["lr"] = lr
        z, x, boxes, negative, *zboxes = sampler.batch(cfg.batch_size, template_boxes=is_gat)
        z, x = torch.from_numpy(z).to(device), torch.from_numpy(x).to(device)
        inputs = (z, x, torch.from_numpy(zboxes[0]).to(device)) if is_gat else (z, x)
        with autocast(device, precision):
            outs = model(*inputs)
        if is_gat:
            label, ltrb, in_box = _gat_targets(boxes, negative, locations)
            loss_cls, loss_loc, loss_cen = gat_losses(
                outs["cls"], outs["loc"], outs["cen"], label.to(device), ltrb.to(device), in_box.to(device)
            )
            loss = cfg.cls_weight * loss_cls + cfg.loc_weight * loss_loc + cfg.cen_weight * loss_cen
        elif is_car:
            label, ltrb = _car_targets(boxes, negative, locations)
            loss_cls, loss_loc, loss_cen = car_losses(
                outs["cls"], outs["loc"], outs["cen"], label.to(device), ltrb.to(device)
            )
            loss = cfg.cls_weight * loss_cls + cfg.loc_weight * loss_loc + cfg.cen_weight * loss_cen
        elif is_ban:
            label, delta = _ban_targets(boxes, negative, points, cfg, sampler.rng)
            loss_cls, loss_loc = ban_losses(outs["cls"], outs["loc"], label.to(device), delta.to(device))
            loss = cfg.cls_weight * loss_cls + cfg.loc_weight * loss_loc
        else:
            label, delta, weight = _targets(boxes, negative, anchors, cfg, sampler.rng)
            loss_cls, loss_loc = rpn_losses(
                outs["cls"], outs["loc"], label.to(device), delta.to(device), weight.to(device)
            )
            loss = cfg.cls_weight * loss_cls + cfg.loc_weight * loss_loc
        opt.zero_grad(set_to_none=True)
        if not torch.isfinite(loss.detach()) or float(loss.detach()) > cfg.loss_skip:
            skipped += 1
        else:
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.grad_clip)
            opt.step()
        seen += cfg.batch_size
        done = step + 1
        if csv is not None and (done % log_every == 0 or done == stop):
            rate = seen / max(time.perf_counter() - t0, 1e-9)
            csv.write(
                step=done,
                epoch=epoch,
                lr=lr,
                loss=float(loss.detach()),
                cls_loss=float(loss_cls.detach()),
                loc_loss=float(loss_loc.detach()),
                skipped=skipped,
                pairs_per_s=rate,
            )
            log.info(
                "step %d/%d epoch %d lr %.5f loss %.4f (cls %.4f loc %.4f)",
                done,
                total,
                epoch,
                lr,
                float(loss.detach()),
                float(loss_cls.detach()),
                float(loss_loc.detach()),
            )
        if done % checkpoint_every == 0 or done == stop:
            _checkpoint(ckpt, done, net, opt, sampler, dist, run_config)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(loss.detach()):.4f}")
    if bar is not None:
        bar.close()
    final = out / "model.safetensors"
    if dist.is_main and stop == total:
        save_state_dict(net, final, half=half_weights)
    cleanup_distributed()
    return final


def export_weights(checkpoint: str | Path, out: str | Path, half: bool = True) -> Path:
    """Write the model of a training ``checkpoint.pt`` as a plain state_dict (official keys) to ``out``
    (for a run stopped before its last step)."""
    from nighttrack.weights import load_state_dict_file

    state = load_state_dict_file(checkpoint)
    if not isinstance(state, dict) or "model" not in state:
        raise ConfigError(f"{checkpoint}: not a training checkpoint (no 'model')")
    return save_state_dict(state["model"], out, half=half)


def _checkpoint(path: Path, step: int, net, opt, sampler: PairSampler, dist, config: dict) -> None:
    states = [generator_state(sampler.rng)]
    if dist.enabled:
        import torch.distributed as tdist

        gathered: list[Any] = [None] * dist.world_size
        tdist.all_gather_object(gathered, states[0])
        states = gathered
    if dist.is_main:
        save_training_state(path, step, net, opt, config=config, data_rng=states)
