"""The Siamese networks: backbone + neck + head, with the official top-level names.

* :class:`SiamRPNModel` (pysot ``ModelBuilder``): ``backbone.``, ``neck.`` (multi-level models only),
  ``rpn_head.``.
* :class:`SiamCARModel` (SiamCAR ``ModelBuilder``): ``backbone.``, ``neck.``, ``car_head.``, ``down.``
  (a 1x1 ``ConvTranspose2d``, weight stored 768 x 256 x 1 x 1 as in the official file).

The networks are stateless: ``template(z)`` returns the template state (the precomputed correlation
kernels), ``track(x, state)`` the head outputs. Inputs are N x 3 x S x S float, BGR, 0-255.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from nighttrack.errors import ConfigError

from .backbones import build_backbone
from .heads import CARHead, DepthwiseRPN, MultiRPN
from .neck import AdjustAllLayer
from .xcorr import xcorr_depthwise


@dataclass(frozen=True)
class ModelConfig:
    """Architecture of one configuration (stored as data in ``presets/*.yaml``).

    Attributes:
        backbone: pysot short name (``alexnetlegacy``, ``mobilenetv2``, ``resnet50``).
        backbone_kwargs: e.g. ``used_layers``, ``width_mult``.
        neck_in: channels into the neck per level; empty = no neck (AlexNet).
        neck_out: channels out of the neck per level.
        head: ``rpn`` (one DepthwiseRPN), ``multirpn`` or ``car``.
        anchor_num: anchors per position (RPN heads).
        weighted: MultiRPN level fusion by learnt softmax weights (else mean).
        head_channels: DepthwiseRPN width (single-level RPN: in = hidden = this; default 256).
    """

    backbone: str
    backbone_kwargs: dict[str, Any] = field(default_factory=dict)
    neck_in: tuple[int, ...] = ()
    neck_out: tuple[int, ...] = ()
    head: str = "rpn"
    anchor_num: int = 5
    weighted: bool = False
    head_channels: int = 256


class SiamRPNModel(nn.Module):
    """SiamRPN++: ``backbone`` -> optional ``neck`` -> depthwise ``rpn_head``."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.backbone = build_backbone(config.backbone, **config.backbone_kwargs)
        if config.neck_in:
            self.neck = AdjustAllLayer(config.neck_in, config.neck_out)
        if config.head == "multirpn":
            self.rpn_head: nn.Module = MultiRPN(config.anchor_num, config.neck_out, config.weighted)
        elif config.head == "rpn":
            c = config.head_channels
            self.rpn_head = DepthwiseRPN(config.anchor_num, c, c)
        else:
            raise ConfigError(f"SiamRPN head: expected 'rpn' or 'multirpn', got {config.head!r}")

    def features(self, img: torch.Tensor) -> Any:
        f = self.backbone(img)
        return self.neck(f) if hasattr(self, "neck") else f

    def template(self, z: torch.Tensor) -> Any:
        """Template crop N x 3 x 127 x 127 -> the correlation kernels (the per-sequence state)."""
        return self.rpn_head.kernels(self.features(z))

    def track(self, x: torch.Tensor, kernels: Any) -> dict[str, torch.Tensor]:
        """Search crop N x 3 x S x S -> ``cls`` N x 2A x s x s and ``loc`` N x 4A x s x s."""
        cls, loc = self.rpn_head.forward_with_kernels(kernels, self.features(x))
        return {"cls": cls, "loc": loc}

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """Training form: template and search batches together."""
        return self.track(x, self.template(z))


class SiamCARModel(nn.Module):
    """SiamCAR: ResNet-50 -> neck -> per-level depthwise xcorr -> concat -> ``down`` -> ``car_head``."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.backbone = build_backbone(config.backbone, **config.backbone_kwargs)
        self.neck = AdjustAllLayer(config.neck_in, config.neck_out)
        width = config.neck_out[0]
        self.car_head = CARHead(width)
        self.down = nn.ConvTranspose2d(width * len(config.neck_out), width, 1, 1)

    def template(self, z: torch.Tensor) -> list[torch.Tensor]:
        """Template crop -> the neck features (the correlation kernels)."""
        return list(self.neck(self.backbone(z)))

    def track(self, x: torch.Tensor, zf: list[torch.Tensor]) -> dict[str, torch.Tensor]:
        """Search crop -> ``cls`` N x 2 x s x s, ``loc`` N x 4 x s x s (ltrb px), ``cen`` N x 1 x s x s."""
        xf = self.neck(self.backbone(x))
        feats = torch.cat([xcorr_depthwise(a, b) for a, b in zip(xf, zf)], dim=1)
        cls, loc, cen = self.car_head(self.down(feats))
        return {"cls": cls, "loc": loc, "cen": cen}

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.track(x, self.template(z))
