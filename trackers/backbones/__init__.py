"""Backbones with pysot's module names (``backbone.`` keys of the official checkpoints).

``build_backbone(name, **kwargs)`` picks one by its pysot short name: ``alexnetlegacy`` (the released
AlexNet model, keys ``features.N``), ``mobilenetv2`` (width 1.4), ``resnet50`` (atrous), and SiamGAT's
``googlenet_ou`` / ``googlenet`` (Inception-v3 to Mixed_6e; box cells truncated / rounded).
"""

from __future__ import annotations

from typing import Any

from torch import nn

from nighttrack.errors import UnknownNameError

from .alexnet import AlexNetLegacy
from .googlenet import GoogLeNet, GoogLeNetRound
from .mobilenet_v2 import MobileNetV2
from .resnet_atrous import ResNet50Atrous

BACKBONES: dict[str, type[nn.Module]] = {
    "alexnetlegacy": AlexNetLegacy,
    "mobilenetv2": MobileNetV2,
    "resnet50": ResNet50Atrous,
    "googlenet_ou": GoogLeNet,
    "googlenet": GoogLeNetRound,
}


def build_backbone(name: str, **kwargs: Any) -> nn.Module:
    """Build backbone ``name`` (``alexnetlegacy``, ``mobilenetv2``, ``resnet50``) with its kwargs."""
    if name not in BACKBONES:
        raise UnknownNameError("backbone", name, BACKBONES)
    return BACKBONES[name](**kwargs)


__all__ = [
    "BACKBONES",
    "AlexNetLegacy",
    "GoogLeNet",
    "GoogLeNetRound",
    "MobileNetV2",
    "ResNet50Atrous",
    "build_backbone",
]
