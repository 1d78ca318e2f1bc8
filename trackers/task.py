"""A frozen tracker's own training loss as an objective for what runs before it (a denoiser, an enhancer).

:class:`TrackerLoss` samples template / search pairs from annotated sequences with pysot's crops
(:mod:`.train_data`), hands both crops to a ``preprocess`` function (the stage being trained, with
gradients), runs the tracker's network on what comes back and returns pysot's loss
(``cls + loc_weight * loc``, :func:`.targets.rpn_losses`). The tracker's weights are frozen and its
network is in eval mode (BatchNorm running statistics): the tracker stays the one the chain plugs in,
and the gradient reaches only the stage.

What the stage sees is what it sees in the chain: the camera's crops as stored, so the training
config ``siamrpnpp-task`` (``presets/train.yaml``) turns pysot's colour and blur augmentations off and
keeps its shift and scale jitter. The batch at a step is a pure function of ``(seed, step)``, so a
resumed run draws the same pairs.

Only anchor-based heads (SiamRPN++ and its variants) are supported: their labels and loss are pysot's.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from nighttrack.errors import ConfigError
from nighttrack.types import TrackSequence

from .family import TRACKERS
from .presets import default_variant, load_variant
from .targets import rpn_losses, training_anchors
from .train import _targets, _train_yaml, load_train_config
from .train_data import PairSampler

#: A stage under training: N x 3 x H x W **BGR 0-255** float crops -> the same, differentiable.
Preprocess = Callable[[torch.Tensor], torch.Tensor]


class TrackerLoss:
    """pysot's training loss of a frozen tracker on pairs from ``sequences``, through ``preprocess``.

    Args:
        sequences: annotated sequences (e.g. SynthDark night frames of a training seed).
        name: tracker family; only ``siamrpnpp`` (anchor head).
        variant: its variant (default: the family's default, ``alex-narrow``).
        weights: its weights (path or registered name; ``None``: the bundled default).
        batch: pairs per call.
        seed: sampling seed; the pairs of step ``k`` depend on ``(seed, k)`` only.
        config: training config of ``presets/train.yaml`` (crop sizes, labels, augmentation).
        device: where the tracker runs.

    Calling it, ``loss(preprocess, step)`` returns ``(loss, cls_loss, loc_loss)``, scalar tensors with
    the graph to ``preprocess``'s parameters.
    """

    def __init__(
        self,
        sequences: Sequence[TrackSequence],
        name: str = "siamrpnpp",
        variant: str | None = None,
        weights: Any = None,
        batch: int = 8,
        seed: int = 0,
        config: str = "siamrpnpp-task",
        device: str = "cpu",
    ):
        variant = variant or default_variant(name)
        spec = load_variant(name, variant)
        if name != "siamrpnpp":
            raise ConfigError(
                f"--task-tracker {name}/{variant}: the tracker-loss term needs an anchor head (siamrpnpp)"
            )
        self.cfg = load_train_config(config)
        built = TRACKERS.build_with_entry(name, variant=variant, weights=weights, device=device)
        self.net = built.net.eval()
        for p in self.net.parameters():
            p.requires_grad_(False)
        p = spec.params
        self.anchors = training_anchors(
            self.cfg.output_size, self.cfg.search_size, self.cfg.stride, p.ratios, p.scales
        )
        self.sampler = PairSampler(sequences, self.cfg, _train_yaml()["color_pca"], seed=seed)
        self.batch, self.seed, self.device = int(batch), int(seed), torch.device(device)
        self.name = f"{name}/{variant}"

    def pairs(self, step: int) -> tuple[torch.Tensor, torch.Tensor, tuple[torch.Tensor, ...]]:
        """The pairs of ``step``: templates B x 3 x 127 x 127, searches B x 3 x 255 x 255 (BGR 0-255
        float) and the anchor labels (cls B x A x S x S, delta B x 4 x A x S x S, weight B x A x S x S)."""
        rng = np.random.default_rng([self.seed, int(step)])
        self.sampler.rng = rng
        z, x, boxes, negative = self.sampler.batch(self.batch)
        targets = tuple(t.to(self.device) for t in _targets(boxes, negative, self.anchors, self.cfg, rng))
        return torch.from_numpy(z).to(self.device), torch.from_numpy(x).to(self.device), targets

    def __call__(self, preprocess: Preprocess, step: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        z, x, (cls, delta, weight) = self.pairs(step)
        outs = self.net(preprocess(z), preprocess(x))
        loss_cls, loss_loc = rpn_losses(outs["cls"], outs["loc"], cls, delta, weight)
        return loss_cls + self.cfg.loc_weight * loss_loc, loss_cls, loss_loc
