"""Training of CGDenoiser (and the learned reference denoisers) on noisy/clean pairs.

The official objective (spec §5): ``sum((D_x - clean)^2) + kl_weight * KL`` with both sums over every
element of the batch; AdamW; gradient-norm clipping; a flat-then-cosine learning rate whose periods
cover the whole run (``nighttrack.training.cosine_with_warmup``); a progressive patch/batch schedule;
the 8 flip/rotation augmentations; bf16 autocast on the CPU (bf16/fp16 on CUDA).

Resumable and reproducible: the batch at a step is a pure function of (seed, step, rank) and the DPE's
noise comes from a generator seeded the same way, so a run killed at any point and resumed from its
last checkpoint (model, optimiser, RNG states, step) continues bit for bit. ``torchrun`` launches
DDP (gloo on CPU, nccl on CUDA); each rank draws its own batches and the gradients are averaged.

Outputs in ``out``: ``checkpoint.pt`` (atomic, every ``checkpoint_every`` steps; the layout every trainer
writes, :mod:`nighttrack.training`), ``log.csv``,
``model.safetensors`` (fp16 inference weights, DPE dropped) and ``train.json`` (preset, command).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import torch
import yaml
from torch import nn

from ..config import from_mapping
from ..errors import ConfigError, InputContractError, UnknownNameError
from ..inference import seed_everything
from ..io import atomic_write_json
from ..precision import autocast
from ..stage import pad_to_multiple
from ..training import (
    CSVLog,
    checkpoint_path,
    cleanup_distributed,
    cosine_with_warmup,
    find_checkpoint,
    init_distributed,
    load_training_state,
    rename_hyperparameters,
    save_training_state,
    stop_step,
)
from ..weights import save_state_dict
from .config import REDUCTION
from .data import PairSampler, find_pairs
from .metrics import psnr, ssim
from .stage import add_upsampled_correction, reduce, run_reduced

log = logging.getLogger(__name__)

LOSSES = ("cgd", "mse_sum", "mse", "l1")
#: How the network sees a training patch (the stage's ``native`` and ``half`` resolutions).
TRAIN_RESOLUTIONS = ("native", *REDUCTION)
#: A frozen feature network for the feature term: N x 3 x H x W RGB [0, 1] -> a map or a list of maps.
Features = Callable[[torch.Tensor], "torch.Tensor | list[torch.Tensor]"]
#: A task term: (the network as trained, RGB [0, 1] N x 3 x H x W -> the same; step) -> a scalar loss
#: (e.g. a frozen tracker's own loss on crops the network denoises; see ``train``'s ``task``).
Task = Callable[[Callable[[torch.Tensor], torch.Tensor], int], torch.Tensor]
LOG_FIELDS = [
    "step",
    "lr",
    "loss",
    "recon",
    "kl",
    "grad_norm",
    "patch",
    "batch",
    "feature",
    "task",
    "sec_per_step",
    "val_psnr",
    "val_ssim",
]


@dataclass(frozen=True)
class TrainPreset:
    """Hyperparameters of one training run (see ``presets/train.yaml``).

    Attributes:
        steps: total optimiser steps (iterations).
        lr, min_lr: peak and final learning rate (AdamW).
        betas, weight_decay: AdamW.
        grad_clip: max global gradient norm (0: off).
        flat_fraction: share of the run at ``lr`` before the cosine decay.
        kl_weight: weight of the summed KL (``cgd`` loss).
        loss: ``cgd`` (summed squared error + kl_weight * KL), ``mse_sum``, ``mse`` or ``l1`` (the last
            two: means).
        stages: progressive schedule, (fraction of the run, patch, batch) each.
        val_every, checkpoint_every, log_every: in steps.
        precision: ``auto`` (see :mod:`nighttrack.precision`), ``fp32``, ``bf16`` or ``fp16`` (CUDA) autocast.
        seed: run seed.
        init: ``default`` (PyTorch's initialisation, as the official code) or ``identity`` (ours: the
            noise decoder's last conv and MKCR's integration start so that the output equals the input,
            so a short run starts at the noisy PSNR instead of below it).
        resolution: ``native`` (the network sees the patch), ``half`` or ``quarter`` (ours: the network
            sees the patch reduced 2x or 4x and its upsampled correction is added to the full patch,
            exactly as the stage's resolution of that name runs it; the loss is taken at full size).
            Patches must then be multiples of 4 x the factor.
        feature_weight: weight of the feature term (ours, 0: off): the summed squared difference between
            a frozen feature network's maps of the output and of the clean patch (e.g. the tracker's
            backbone, so the denoiser keeps what the tracker correlates; see :func:`train`'s ``features``).
        task_weight: weight of the task term (ours, 0: off): a frozen tracker's own training loss on
            night crops that the network denoises (see :func:`train`'s ``task``).
        latents: ``posterior`` (the official training: CGD's latents come from the DPE, which sees the
            clean patch, and the KL ties them to the prior) or ``mean`` (ours: the prior-mean latents
            the stage runs with, no DPE; the pixel loss then constrains exactly the inference output,
            as the task term does).
    """

    name: str
    steps: int
    lr: float
    min_lr: float
    betas: tuple[float, float]
    weight_decay: float
    grad_clip: float
    flat_fraction: float
    kl_weight: float
    loss: str
    stages: tuple[tuple[float, int, int], ...]
    val_every: int
    checkpoint_every: int
    log_every: int
    precision: str
    seed: int
    init: str = "default"
    resolution: str = "native"
    feature_weight: float = 0.0
    task_weight: float = 0.0
    latents: str = "posterior"

    def stage_at(self, step: int) -> tuple[int, int]:
        """(patch, batch) at ``step``."""
        edge = 0.0
        for fraction, patch, batch in self.stages:
            edge += fraction * self.steps
            if step < round(edge):
                return int(patch), int(batch)
        return int(self.stages[-1][1]), int(self.stages[-1][2])

    def lr_at(self, step: int) -> float:
        return float(
            cosine_with_warmup(
                step, self.steps, self.lr, self.min_lr, flat=int(self.flat_fraction * self.steps)
            )
        )


@lru_cache(maxsize=1)
def _train_presets() -> dict[str, dict[str, Any]]:
    return yaml.safe_load(resources.files("nighttrack.denoisers").joinpath("presets/train.yaml").read_text())


def get_train_preset(name: str, **overrides: Any) -> TrainPreset:
    """A stored training preset, with overrides (``steps=...``, ``precision=...``).

    A preset key or an override under a name of earlier versions (``iters``, ``ckpt_every``:
    :data:`nighttrack.training.RENAMED_HYPERPARAMETERS`) is read under today's name, with a warning.
    """
    presets = _train_presets()
    if name not in presets:
        raise UnknownNameError("training preset", name, presets)
    source = f"presets/train.yaml: preset '{name}'"
    given = rename_hyperparameters({k: v for k, v in overrides.items() if v is not None}, "overrides")
    values = {**rename_hyperparameters(presets[name], source), **given}
    hp = from_mapping(TrainPreset, {**values, "name": name}, source)
    if hp.init not in ("default", "identity"):
        raise ConfigError(f"{source}: init must be default or identity")
    if hp.loss not in LOSSES:
        raise ConfigError(f"{source}: loss must be one of {LOSSES}")
    if hp.latents not in ("posterior", "mean"):
        raise ConfigError(f"{source}: latents must be posterior or mean")
    if hp.resolution not in TRAIN_RESOLUTIONS:
        raise ConfigError(f"{source}: resolution must be one of {TRAIN_RESOLUTIONS}")
    if abs(sum(s[0] for s in hp.stages) - 1.0) > 1e-3:
        raise ConfigError(f"{source}: stage fractions must sum to 1")
    return hp


def make_net(model: str, config: str | None = None, variant: str = "full") -> nn.Module:
    """A trainable network: ``cgd`` (with its DPE), ``dncnn`` or ``restormer``."""
    if model in ("cgd", "cgd-full", "cgd-mkcr", "cgd-nrtc"):
        from .cgd import CGD
        from .config import get_config

        if model != "cgd" and model != "cgd-full":
            variant = model.split("-", 1)[1]
        flags = {"full": (True, True), "mkcr": (True, False), "nrtc": (False, True)}
        if variant not in flags:
            raise InputContractError(f"variant: expected full, mkcr or nrtc, got {variant!r}")
        mkcr, nrtc = flags[variant]
        return CGD(get_config(config or "small", mkcr=mkcr, nrtc=nrtc, with_pe=True))
    if model == "dncnn":
        from .dncnn import DnCNN

        return DnCNN()
    if model == "restormer":
        from .restormer import Restormer

        return Restormer()
    raise UnknownNameError("trainable denoiser", model, ["cgd", "cgd-mkcr", "cgd-nrtc", "dncnn", "restormer"])


def export_weights(
    checkpoint: str | Path,
    out: str | Path,
    model: str = "cgd",
    config: str | None = None,
    variant: str = "full",
) -> Path:
    """Write the fp16 inference weights (DPE dropped) of a training checkpoint, e.g. of an unfinished run."""
    net = make_net(model, config, variant)
    step = load_training_state(checkpoint, net, restore_rng=False)["step"]
    state = {k: v for k, v in net.state_dict().items() if not k.startswith("pe.")}
    log.info("%s: exporting step %d to %s", checkpoint, step, out)
    return save_state_dict(state, out, half=True)


@torch.no_grad()
def identity_init(net: nn.Module) -> None:
    """Make a CGD output its input at the start: zero noise map, MKCR integration = pass d_x through."""
    decoder = getattr(net, "residual_decoder", None)
    if decoder is None:
        return
    decoder.compress.weight.zero_()
    decoder.compress.bias.zero_()
    refinement = getattr(net, "refinement", None)
    if refinement is not None:
        weight = refinement.down.weight  # (3 + 3K) in x 3 out x 1 x 1
        weight.zero_()
        for c in range(3):
            weight[c, c] = 1.0
        refinement.down.bias.zero_()


class _TrainStep(nn.Module):
    """What DDP wraps: one training forward returning (output, kl); ``posterior``: the DPE's latents."""

    def __init__(self, net: nn.Module, posterior: bool = True):
        super().__init__()
        self.net = net
        self.posterior = posterior

    def forward(self, clean: torch.Tensor, noisy: torch.Tensor, generator: torch.Generator | None):
        if self.posterior and hasattr(self.net, "forward_train"):
            return self.net.forward_train(clean, noisy, generator)
        return self.net(noisy), torch.zeros((), device=noisy.device)


def feature_distance(features: Features, pred: torch.Tensor, clean: torch.Tensor) -> torch.Tensor:
    """Summed squared difference of the feature maps of ``pred`` and ``clean`` (the clean side detached)."""
    with torch.no_grad():
        target = features(clean)
    out = features(pred)
    if isinstance(out, torch.Tensor):
        out, target = [out], [target]
    return sum(((a.float() - b.float()) ** 2).sum() for a, b in zip(out, target, strict=True))


def run_as_stage(net: nn.Module, x: torch.Tensor, factor: int) -> torch.Tensor:
    """``net`` on RGB [0, 1] N x 3 x H x W as the stage runs it at reduction ``factor`` (1: native),
    prior-mean latents, clamped to [0, 1]; differentiable (the task term's view of the network)."""
    h, w = x.shape[2:]
    out = run_reduced(net, x, factor) if factor > 1 else net(pad_to_multiple(x, 4)[0])
    return out[:, :, :h, :w].clamp(0, 1)


def load_inference_weights(net: nn.Module, weights: str | Path) -> None:
    """Load inference weights (no DPE, e.g. a bundled ``cgd/small``) into a trainable network: every key of
    the file must match; only the DPE's (``pe.*``) may be missing, as they are not in inference files."""
    from ..weights import compare_state_dict, read_state_dict, resolve_weights
    from .family import WEIGHTS

    path = resolve_weights(weights, WEIGHTS, "denoiser weights (--init-weights)")
    state = read_state_dict(path)
    missing, unexpected, misshaped = compare_state_dict(net, state)
    missing = [k for k in missing if not k.startswith("pe.")]
    unexpected += misshaped
    if missing or unexpected:
        raise ConfigError(
            f"{weights}: not weights of this network (missing {missing[:3]}, unexpected or of another "
            f"shape {unexpected[:3]}); pass --config of the network they were trained as"
        )
    net.load_state_dict(state, strict=False)


def _generator(seed: int, step: int, rank: int) -> torch.Generator:
    return torch.Generator().manual_seed((seed * 1_000_003 + step * 7_919 + rank * 104_729) % (2**63))


@torch.no_grad()
def validate(
    net: nn.Module, pairs: list, device: torch.device, limit: int = 0, resolution: str = "native"
) -> tuple[float, float]:
    """Mean PSNR / SSIM of the network (prior-mean latents) on validation pairs, at ``resolution``."""
    from ..stage import bgr_to_tensor
    from .data import load_pair

    was_training = net.training
    net.eval()
    ps, ss = [], []
    for noisy_path, clean_path in pairs[: limit or None]:
        a, b = load_pair(noisy_path, clean_path)
        x, y = bgr_to_tensor(a).to(device), bgr_to_tensor(b).to(device)
        out = run_as_stage(net, x, REDUCTION.get(resolution, 1))
        ps.append(psnr(out, y))
        ss.append(ssim(out, y))
    net.train(was_training)
    return sum(ps) / len(ps), sum(ss) / len(ss)


def train(
    model: str,
    data: str | Path,
    out: str | Path,
    preset: str = "cpu-small",
    config: str | None = None,
    variant: str = "full",
    device: str = "cpu",
    resume: bool = True,
    val_limit: int = 0,
    progress: bool = True,
    command: str | None = None,
    max_steps: int | None = None,
    features: Features | None = None,
    task: Task | None = None,
    init_weights: str | Path | None = None,
    **overrides: Any,
) -> dict[str, Any]:
    """Train ``model`` on the pairs under ``data``; returns a summary (steps, last metrics, paths).

    ``overrides`` replace preset fields (``steps``, ``lr``, ``precision``, ``seed``, ``checkpoint_every``,
    ``log_every``, ...).
    ``features``: the frozen feature network of the preset's feature term (required when its
    ``feature_weight`` > 0; the CLI builds it from a tracker with ``--feature-tracker``).
    ``task``: the task term (required when ``task_weight`` > 0): called with the network as the stage
    runs it at the preset's resolution (RGB [0, 1] in and out, clamped) and the step; the CLI builds it
    from a frozen tracker's loss on annotated night sequences with ``--task-tracker``.
    ``init_weights``: start from these inference weights (a fine-tune; ignored when resuming).
    A checkpoint in ``out/checkpoint.pt`` (or an earlier layout's ``out/checkpoints/last.pt``) is
    resumed unless ``resume=False``. ``max_steps`` ends this call after that many steps (checkpointed)
    without changing the run's schedule, as a kill would; the same call again continues it.
    """
    hp = get_train_preset(preset, **overrides)
    if hp.feature_weight > 0 and features is None:
        raise ConfigError(
            f"training preset '{hp.name}': feature_weight {hp.feature_weight} needs a feature network "
            "(--feature-tracker NAME)"
        )
    if hp.task_weight > 0 and task is None:
        raise ConfigError(
            f"training preset '{hp.name}': task_weight {hp.task_weight} needs a task term "
            "(--task-tracker NAME)"
        )
    dist = init_distributed(device)
    dev = torch.device(f"cuda:{dist.local_rank}" if device.startswith("cuda") else device)
    out = Path(out)
    ckpt = checkpoint_path(out)
    run_config = {"model": model, "config": config, "variant": variant, "preset": hp.name,
                  "train": dataclasses.asdict(hp)}  # fmt: skip
    train_pairs = find_pairs(data, "train")
    val_pairs = find_pairs(data, "val", required=False)
    seed_everything(hp.seed)
    net = make_net(model, config, variant).to(dev)
    if hp.init == "identity":
        identity_init(net)
    if init_weights is not None:
        load_inference_weights(net, init_weights)
    opt = torch.optim.AdamW(net.parameters(), lr=hp.lr, betas=hp.betas, weight_decay=hp.weight_decay)
    start = 0
    found = find_checkpoint(out) if resume else None
    if found is not None:
        start = load_training_state(found, net, opt)["step"]
        log.info("resumed %s at step %d", found, start)
    step_module: nn.Module = _TrainStep(net, posterior=hp.latents == "posterior")
    if dist.enabled:
        from torch.nn.parallel import DistributedDataParallel

        step_module = DistributedDataParallel(
            step_module, device_ids=[dev.index] if dev.type == "cuda" else None
        )
    sampler = PairSampler(train_pairs, seed=hp.seed)
    csv = CSVLog(out / "log.csv", LOG_FIELDS, resume_step=start) if dist.is_main else None
    if dist.is_main:
        atomic_write_json(
            out / "train.json",
            {
                "model": model, "variant": variant, "config": config,
                "preset": dataclasses.asdict(hp), "data": str(data), "train_pairs": len(train_pairs),
                "val_pairs": len(val_pairs), "world_size": dist.world_size,
                "command": command or " ".join(sys.argv),
            },
        )  # fmt: skip
    bar = None
    if progress and dist.is_main:
        from tqdm import tqdm

        bar = tqdm(total=hp.steps, initial=start, desc=f"train {model}", dynamic_ncols=True, leave=False)
    net.train()
    last: dict[str, Any] = {}
    val_psnr = val_ssim = float("nan")
    tick = time.perf_counter()
    end = stop_step(start, hp.steps, max_steps)
    for step in range(start, end):
        lr = hp.lr_at(step)
        for group in opt.param_groups:
            group["lr"] = lr
        patch, batch = hp.stage_at(step)
        noisy, clean = (t.to(dev) for t in sampler.batch(step, patch, batch, rank=dist.rank))
        factor = REDUCTION.get(hp.resolution, 1)
        if factor > 1:
            noisy_in, clean_in = reduce(noisy, factor), reduce(clean, factor)
        else:
            noisy_in, clean_in = noisy, clean
        with autocast(dev, hp.precision):
            pred, kl = step_module(clean_in, noisy_in, _generator(hp.seed, step, dist.rank))
        pred, kl = pred.float(), kl.float()
        if factor > 1:
            pred = add_upsampled_correction(noisy, noisy_in, pred, factor)
        if hp.loss == "l1":
            recon = (pred - clean).abs().mean()
        elif hp.loss == "mse":
            recon = ((pred - clean) ** 2).mean()
        else:
            recon = ((pred - clean) ** 2).sum()
        loss = recon + (hp.kl_weight * kl if hp.loss == "cgd" else 0.0)
        feature = torch.zeros(())
        if hp.feature_weight > 0:
            feature = feature_distance(features, pred, clean)
            loss = loss + hp.feature_weight * feature
        task_loss = torch.zeros(())
        if hp.task_weight > 0:
            task_loss = task(functools.partial(run_as_stage, net, factor=factor), step)
            loss = loss + hp.task_weight * task_loss
        if not torch.isfinite(loss):
            raise FloatingPointError(f"step {step}: loss is {loss.item()} (lower lr or use fp32)")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        clip = hp.grad_clip if hp.grad_clip > 0 else math.inf
        grad_norm = float(torch.nn.utils.clip_grad_norm_(net.parameters(), clip))
        opt.step()
        done = step + 1
        if dist.is_main and hp.val_every and val_pairs and (done % hp.val_every == 0 or done == hp.steps):
            val_psnr, val_ssim = validate(net, val_pairs, dev, val_limit, hp.resolution)
            log.info("step %d: val PSNR %.3f dB, SSIM %.4f", done, val_psnr, val_ssim)
        if dist.is_main and (done % hp.log_every == 0 or done == hp.steps):
            now = time.perf_counter()
            last = dict(
                step=done, lr=lr, loss=loss.item(), recon=recon.item(), kl=kl.item(),
                feature=feature.item(), task=task_loss.item(), grad_norm=grad_norm,
                patch=patch, batch=batch, sec_per_step=(now - tick) / hp.log_every,
                val_psnr=val_psnr, val_ssim=val_ssim,
            )  # fmt: skip
            tick = now
            csv.write(**last)
            val_psnr = val_ssim = float("nan")
        if dist.is_main and (done % hp.checkpoint_every == 0 or done in (hp.steps, end)):
            save_training_state(ckpt, done, net, opt, config=run_config)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(loss):.4g}", patch=patch)
    if bar is not None:
        bar.close()
    result: dict[str, Any] = {"steps": end, "last": last, "checkpoint": str(ckpt), "model": net}
    if dist.is_main:
        state = {k: v for k, v in net.state_dict().items() if not k.startswith("pe.")}
        result["weights"] = str(save_state_dict(state, out / "model.safetensors", half=True))
    if dist.enabled:
        import torch.distributed as tdist

        tdist.barrier()
    cleanup_distributed()
    return result
