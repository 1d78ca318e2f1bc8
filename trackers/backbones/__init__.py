"""Backbones with pysot's module names (``backbone.`` keys of the official checkpoints).

``build_backbone(name, **kwargs)`` picks one by its pysot short name: ``alexnetlegacy`` (the released
AlexNet model, keys ``features.N``), ``mobilenetv2`` (width 1.4) and ``resnet50`` (atrous).
"""

from __future__ import annotations

from typing import Any

from torch import nn

from nighttrack.errors import UnknownNameError

from .alexnet import AlexNetLegacy
from .mobilenet_v2 import MobileNetV2
from .resnet_atrous import ResNet50Atrous

BACKBONES: dict[str, type[nn.Module]] = {
    "alexnetlegacy": AlexNetLegacy,
    "mobilenetv2": MobileNetV2,
    "resnet50": ResNet50Atrous,
}


def build_backbone(name: str, **kwargs: Any) -> nn.Module:
    """Build backbone ``name`` (``alexnetlegacy``, ``mobilenetv2``, ``resnet50``) with its kwargs."""
    if name not in BACKBONES:
        raise UnknownNameError("backbone", name, BACKBONES)
    return BACKBONES[name](**kwargs)


__all__ = ["BACKBONES", "AlexNetLegacy", "MobileNetV2", "ResNet50Atrous", "build_backbone"]
