"""SiamGAT's graph attention union (``Graph_Attention_Union``, keys ``attention.`` in the checkpoints).

Every search location (a node of the search graph) gathers a message from every template location:
with q = ``query``(x) (1x1 conv, bias) on the search map and s = ``support``(z) on the template map, the
weights are softmax over the template locations of q_i . s_j, the message is the weighted sum of
``g``(z) (1x1 conv + BN + ReLU, shared by both maps), and the output is ``fi``([message, g(x)])
(concat, 1x1 conv 2C -> C_out + BN + ReLU). Template B x C x Hz x Wz, search B x C x Hx x Wx ->
B x C_out x Hx x Wx.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def attention_message(xq: torch.Tensor, zs: torch.Tensor, zg: torch.Tensor) -> torch.Tensor:
    """The messages: B x C x Hx x Wx from queries ``xq`` (B x C x Hx x Wx), template supports ``zs``
    (B x C x Hz x Wz) and template values ``zg`` (B x C x Hz x Wz); softmax over the Hz * Wz locations."""
    b, c, h, w = xq.shape
    q = xq.reshape(b, c, h * w).permute(0, 2, 1)  # B x HWx x C
    s = zs.reshape(b, zs.shape[1], -1)  # B x C x HWz
    v = zg.reshape(b, zg.shape[1], -1).permute(0, 2, 1)  # B x HWz x C
    weights = F.softmax(torch.matmul(q, s), dim=2)
    return torch.matmul(weights, v).permute(0, 2, 1).reshape(b, c, h, w)


class GraphAttentionUnion(nn.Module):
    """``support`` / ``query`` (1x1 conv with bias), ``g`` (1x1 conv, BN, ReLU), ``fi`` (1x1 conv, BN, ReLU).

    :meth:`template` computes the template side once per sequence; :meth:`fuse` the search side; their
    composition is :meth:`forward` (the official ``forward(zf, xf)``).
    """

    def __init__(self, in_channels: int = 256, out_channels: int = 256):
        super().__init__()
        self.support = nn.Conv2d(in_channels, in_channels, 1, 1)
        self.query = nn.Conv2d(in_channels, in_channels, 1, 1)
        self.g = nn.Sequential(
            nn.Conv2d(in_channels, in_channels, 1, 1),
            nn.BatchNorm2d(in_channels),
            nn.ReLU(inplace=True),
        )
        self.fi = nn.Sequential(
            nn.Conv2d(in_channels * 2, out_channels, 1, 1),
            nn.BatchNorm2d(out_channels),
            nn.ReLU(inplace=True),
        )

    def template(self, zf: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Template map -> (support(zf), g(zf)), the per-sequence state."""
        return self.support(zf), self.g(zf)

    def fuse(self, state: tuple[torch.Tensor, torch.Tensor], xf: torch.Tensor) -> torch.Tensor:
        """Search map and the template state -> the fused map (B x C_out x Hx x Wx)."""
        zs, zg = state
        message = attention_message(self.query(xf), zs, zg)
        return self.fi(torch.cat([message, self.g(xf)], 1))

    def forward(self, zf: torch.Tensor, xf: torch.Tensor) -> torch.Tensor:
        return self.fuse(self.template(zf), xf)
