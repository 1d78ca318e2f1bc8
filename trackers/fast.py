"""The fast inference network (``build_tracker(..., fast=True)``; trackers.md §8 on where time goes).

:func:`optimize_for_inference` returns a copy of a trained network, for inference only, with

* every Conv2d + BatchNorm2d pair folded into one conv (eval statistics);
* each DepthwiseRPN's ``cls`` and ``loc`` branches fused: one search adapter conv with both weight
  sets, one depthwise correlation over both kernels, and grouped 1x1 heads (groups = 2);
* channels-last memory format (faster convs on CPU with oneDNN, and with bf16 autocast on AMX).

Template kernels are computed once at ``init`` in every mode (pysot recomputes them each frame).
The folded network is numerically equal to the original up to float rounding; with ``precision="bf16"``
the boxes move by the amounts ``nighttrack bench --part trackers`` reports. The copy's state_dict keys are not
the official ones: load weights into the original network first, then optimise.
"""

from __future__ import annotations

import copy
import re

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from .heads.rpn import DepthwiseRPN
from .xcorr import xcorr_depthwise


def fold_batchnorm(module: nn.Module) -> nn.Module:
    """Fold Conv2d -> BatchNorm2d pairs in place: consecutive Sequential children, and sibling attributes
    ``convN`` / ``bnN`` (ResNet stems and bottlenecks). Returns ``module``."""
    for child in module.children():
        fold_batchnorm(child)
    if isinstance(module, nn.Sequential):
        names = list(module._modules)
        for a, b in zip(names, names[1:]):
            conv, bn = module._modules[a], module._modules[b]
            if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
                module._modules[a] = fuse_conv_bn_eval(conv, bn)
                module._modules[b] = nn.Identity()
    for name in list(module._modules):
        m = re.fullmatch(r"conv(\d+)", name)
        if not m or f"bn{m.group(1)}" not in module._modules:
            continue
        conv, bn = module._modules[name], module._modules[f"bn{m.group(1)}"]
        if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
            module._modules[name] = fuse_conv_bn_eval(conv, bn)
            module._modules[f"bn{m.group(1)}"] = nn.Identity()
    return module


def _conv(seq: nn.Sequential) -> nn.Conv2d:
    return next(m for m in seq if isinstance(m, nn.Conv2d))


class FusedDepthwiseRPN(nn.Module):
    """A folded DepthwiseRPN with its ``cls`` and ``loc`` branches run as one (same outputs)."""

    def __init__(self, rpn: DepthwiseRPN):
        super().__init__()
        cls, loc = rpn.cls, rpn.loc
        self.hidden = _conv(cls.conv_search).out_channels
        self.n_cls = cls.head[3].out_channels
        self.n_loc = loc.head[3].out_channels

        def cat_conv(a: nn.Conv2d, b: nn.Conv2d, groups: int = 1, pad_to: int | None = None) -> nn.Conv2d:
            wa, wb = a.weight, b.weight
            ba = a.bias if a.bias is not None else torch.zeros(a.out_channels)
            bb = b.bias if b.bias is not None else torch.zeros(b.out_channels)
            if pad_to is not None:  # grouped convs need equal groups: pad the smaller branch with zeros
                wa = torch.cat([wa, wa.new_zeros((pad_to - wa.shape[0],) + wa.shape[1:])])
                ba = torch.cat([ba, ba.new_zeros(pad_to - ba.shape[0])])
            conv = nn.Conv2d(wa.shape[1] * groups, wa.shape[0] + wb.shape[0], a.kernel_size, groups=groups)
            conv.weight.data = torch.cat([wa, wb]).detach().clone()
            conv.bias.data = torch.cat([ba, bb]).detach().clone()
            return conv

        self.kernel_conv = cat_conv(_conv(cls.conv_kernel), _conv(loc.conv_kernel))
        self.search_conv = cat_conv(_conv(cls.conv_search), _conv(loc.conv_search))
        self.head1 = cat_conv(_conv(cls.head), _conv(loc.head), groups=2)
        width = max(self.n_cls, self.n_loc)
        self.head2 = cat_conv(cls.head[3], loc.head[3], groups=2, pad_to=width)
        self.width = width

    def kernels(self, z: torch.Tensor) -> torch.Tensor:
        return F.relu(self.kernel_conv(z))

    def forward_with_kernels(self, k: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s = F.relu(self.search_conv(x))
        feat = xcorr_depthwise(s, k)
        out = self.head2(F.relu(self.head1(feat)))
        return out[:, : self.n_cls], out[:, self.width : self.width + self.n_loc]

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_with_kernels(self.kernels(z), x)


def _fuse_rpns(module: nn.Module) -> None:
    for name, child in list(module.named_children()):
        if isinstance(child, DepthwiseRPN):
            setattr(module, name, FusedDepthwiseRPN(child))
        else:
            _fuse_rpns(child)


@torch.no_grad()
def optimize_for_inference(net: nn.Module) -> nn.Module:
    """An inference-only copy of ``net`` (eval mode): BN folded, RPN branches fused, channels-last."""
    fast = copy.deepcopy(net).eval()
    fold_batchnorm(fast)
    _fuse_rpns(fast)
    fast = fast.to(memory_format=torch.channels_last)
    for p in fast.parameters():
        p.requires_grad_(False)
    return fast
