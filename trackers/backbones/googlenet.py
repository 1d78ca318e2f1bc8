"""SiamGAT's GoogLeNet backbone (``googlenet_ou`` / ``googlenet``): Inception-v3 up to ``Mixed_6e``.

Input N x 3 x S x S float, BGR 0-255; the network turns it into RGB in [-1, 1] itself. Inception-v3's
stem and blocks ``Mixed_5b`` ... ``Mixed_6e`` (the max-pool after ``Conv2d_4a_3x3`` removed), total stride
8, then ``channel_reduce`` (1x1 conv 768 -> 256 with bias + BN) to 256 channels. Feature ``k`` of the map
is centred on crop pixel 8 k + 13.

* **Search** (no box): the map (33 x 33 at 287) is cropped by ``crop_pad`` = 4 on each side -> 25 x 25,
  so feature ``k`` sits at pixel 8 k + 45 (the tracker's ``OFFSET``).
* **Template** (with its box): the 13 x 13 map (at 127) is multiplied by a 0/1 mask of the box before
  ``channel_reduce`` (:func:`template_mask`); it is not cropped.

The two official names differ only in how the box is turned into map cells: ``googlenet_ou`` (the
``siamgat_googlenet`` config) truncates towards zero, ``googlenet`` (the GOT-10k / LaSOT / TrackingNet
configs) rounds. Keys (``backbone.`` in the checkpoints) are torchvision's Inception-v3 names
(``Conv2d_1a_3x3.conv.weight``, ``Mixed_6e.branch7x7dbl_5.bn.running_var``, ...) plus
``channel_reduce.{0,1}``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

#: BatchNorm epsilon of every Inception conv and of ``channel_reduce`` (Inception-v3's).
BN_EPS = 0.001


def _w(channels: int, width_mult: float) -> int:
    return max(1, int(channels * width_mult))


class BasicConv2d(nn.Module):
    """Conv (no bias) -> BN (eps 1e-3) -> ReLU; keys ``conv``, ``bn``."""

    def __init__(self, in_channels: int, out_channels: int, **kwargs):
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, bias=False, **kwargs)
        self.bn = nn.BatchNorm2d(out_channels, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn(self.conv(x)))


class InceptionA(nn.Module):
    """1x1 | 1x1 -> 5x5 | 1x1 -> 3x3 -> 3x3 | avg-pool -> 1x1, concatenated (same spatial size)."""

    def __init__(self, in_channels: int, pool_features: int, width_mult: float = 1.0):
        super().__init__()
        c64, c48, c96 = (_w(c, width_mult) for c in (64, 48, 96))
        pool = _w(pool_features, width_mult)
        self.branch1x1 = BasicConv2d(in_channels, c64, kernel_size=1)
        self.branch5x5_1 = BasicConv2d(in_channels, c48, kernel_size=1)
        self.branch5x5_2 = BasicConv2d(c48, c64, kernel_size=5, padding=2)
        self.branch3x3dbl_1 = BasicConv2d(in_channels, c64, kernel_size=1)
        self.branch3x3dbl_2 = BasicConv2d(c64, c96, kernel_size=3, padding=1)
        self.branch3x3dbl_3 = BasicConv2d(c96, c96, kernel_size=3, padding=1)
        self.branch_pool = BasicConv2d(in_channels, pool, kernel_size=1)
        self.out_channels = c64 + c64 + c96 + pool

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a = self.branch1x1(x)
        b = self.branch5x5_2(self.branch5x5_1(x))
        c = self.branch3x3dbl_3(self.branch3x3dbl_2(self.branch3x3dbl_1(x)))
        d = self.branch_pool(F.avg_pool2d(x, kernel_size=3, stride=1, padding=1))
        return torch.cat([a, b, c, d], 1)


class InceptionB(nn.Module):
    """Grid reduction (stride 2, no padding): 3x3 | 1x1 -> 3x3 -> 3x3 | max-pool, concatenated."""

    def __init__(self, in_channels: int, width_mult: float = 1.0):
        super().__init__()
        c384, c64, c96 = (_w(c, width_mult) for c in (384, 64, 96))
        self.branch3x3 = BasicConv2d(in_channels, c384, kernel_size=3, stride=2)
        self.branch3x3dbl_1 = BasicConv2d(in_channels, c64, kernel_size=1)
        self.branch3x3dbl_2 = BasicConv2d(c64, c96, kernel_size=3, padding=1)
        self.branch3x3dbl_3 = BasicConv2d(c96, c96, kernel_size=3, stride=2)
        self.out_channels = c384 + c96 + in_channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a = self.branch3x3(x)
        b = self.branch3x3dbl_3(self.branch3x3dbl_2(self.branch3x3dbl_1(x)))
        c = F.max_pool2d(x, kernel_size=3, stride=2)
        return torch.cat([a, b, c], 1)


class InceptionC(nn.Module):
    """Factorised 7x7: 1x1 | 1x7 -> 7x1 | (7x1 -> 1x7) x 2 | avg-pool -> 1x1, each to 192 channels."""

    def __init__(self, in_channels: int, channels_7x7: int, width_mult: float = 1.0):
        super().__init__()
        c7, c192 = _w(channels_7x7, width_mult), _w(192, width_mult)
        self.branch1x1 = BasicConv2d(in_channels, c192, kernel_size=1)
        self.branch7x7_1 = BasicConv2d(in_channels, c7, kernel_size=1)
        self.branch7x7_2 = BasicConv2d(c7, c7, kernel_size=(1, 7), padding=(0, 3))
        self.branch7x7_3 = BasicConv2d(c7, c192, kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7dbl_1 = BasicConv2d(in_channels, c7, kernel_size=1)
        self.branch7x7dbl_2 = BasicConv2d(c7, c7, kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7dbl_3 = BasicConv2d(c7, c7, kernel_size=(1, 7), padding=(0, 3))
        self.branch7x7dbl_4 = BasicConv2d(c7, c7, kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7dbl_5 = BasicConv2d(c7, c192, kernel_size=(1, 7), padding=(0, 3))
        self.branch_pool = BasicConv2d(in_channels, c192, kernel_size=1)
        self.out_channels = 4 * c192

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a = self.branch1x1(x)
        b = self.branch7x7_3(self.branch7x7_2(self.branch7x7_1(x)))
        c = self.branch7x7dbl_1(x)
        for layer in (self.branch7x7dbl_2, self.branch7x7dbl_3, self.branch7x7dbl_4, self.branch7x7dbl_5):
            c = layer(c)
        d = self.branch_pool(F.avg_pool2d(x, kernel_size=3, stride=1, padding=1))
        return torch.cat([a, b, c, d], 1)


def to_inception_input(x: torch.Tensor) -> torch.Tensor:
    """N x 3 x S x S BGR 0-255 -> RGB in [-1, 1] ((v - 127.5) / 127.5), as the official forward does."""
    half = 255 / 2
    return (x.flip(1) - half) / half


def template_mask(
    roi: torch.Tensor,
    size: int,
    offset: float = 13,
    stride: float = 8,
    limit: int = 12,
    rounding: str = "truncate",
) -> torch.Tensor:
    """The 0/1 mask of the template box on an N x C x size x size map: N x 1 x size x size.

    Args:
        roi: N x 4 boxes (x1, y1, x2, y2) in template-crop px (float).
        size: the map side (13 at 127).
        offset, stride: map geometry (``BACKBONE.OFFSET`` 13, ``BACKBONE.STRIDE`` 8).
        limit: exclusive upper cell bound (the official code writes 12, so the last row and column of
            the 13 x 13 map are always masked out; the checkpoints were trained that way).
        rounding: ``"truncate"`` (towards zero, ``googlenet_ou``) or ``"round"`` (half to even,
            ``googlenet``).

    Box corner v becomes cell ``(v + 1 - offset + stride / 2) / stride - 1`` (rounded as above); the
    mask is 1 on rows [max(0, y1), min(y2, limit)) and columns [max(0, x1), min(x2, limit)).
    """
    cells = (roi + 1 - offset + stride / 2) / stride - 1
    cells = torch.round(cells) if rounding == "round" else cells
    cells = cells.int()  # towards zero
    mask = torch.zeros(roi.shape[0], 1, size, size)
    for i, (x1, y1, x2, y2) in enumerate(cells.tolist()):
        # the official slice end can be negative (wrapping) only for a box wholly in the crop's first
        # 16 px, which tracking and training never produce; here it stays an empty range
        mask[i, :, max(0, y1) : max(0, min(y2, limit)), max(0, x1) : max(0, min(x2, limit))] = 1
    return mask


class GoogLeNet(nn.Module):
    """Inception-v3 to ``Mixed_6e`` + ``channel_reduce`` (``googlenet_ou``: box cells truncated).

    Args:
        width_mult: scales every inner width (1.0 = official; e.g. 0.125 for tests, same keys).
        out_channels: ``channel_reduce`` output (256).
        crop_pad: search-map border cropped on each side (``BACKBONE.CROP_PAD`` 4).
        roi_offset, roi_stride, mask_limit: :func:`template_mask` geometry (13, 8, 12).
    """

    rounding = "truncate"

    def __init__(
        self,
        width_mult: float = 1.0,
        out_channels: int = 256,
        crop_pad: int = 4,
        roi_offset: float = 13,
        roi_stride: float = 8,
        mask_limit: int = 12,
    ):
        super().__init__()
        w = lambda c: _w(c, width_mult)  # noqa: E731
        self.Conv2d_1a_3x3 = BasicConv2d(3, w(32), kernel_size=3, stride=2)
        self.Conv2d_2a_3x3 = BasicConv2d(w(32), w(32), kernel_size=3)
        self.Conv2d_2b_3x3 = BasicConv2d(w(32), w(64), kernel_size=3, padding=1)
        self.Conv2d_3b_1x1 = BasicConv2d(w(64), w(80), kernel_size=1)
        self.Conv2d_4a_3x3 = BasicConv2d(w(80), w(192), kernel_size=3)
        self.Mixed_5b = InceptionA(w(192), pool_features=32, width_mult=width_mult)
        self.Mixed_5c = InceptionA(self.Mixed_5b.out_channels, pool_features=64, width_mult=width_mult)
        self.Mixed_5d = InceptionA(self.Mixed_5c.out_channels, pool_features=64, width_mult=width_mult)
        self.Mixed_6a = InceptionB(self.Mixed_5d.out_channels, width_mult=width_mult)
        c = self.Mixed_6a.out_channels
        self.Mixed_6b = InceptionC(c, channels_7x7=128, width_mult=width_mult)
        self.Mixed_6c = InceptionC(self.Mixed_6b.out_channels, channels_7x7=160, width_mult=width_mult)
        self.Mixed_6d = InceptionC(self.Mixed_6c.out_channels, channels_7x7=160, width_mult=width_mult)
        self.Mixed_6e = InceptionC(self.Mixed_6d.out_channels, channels_7x7=192, width_mult=width_mult)
        self.channel_reduce = nn.Sequential(
            nn.Conv2d(self.Mixed_6e.out_channels, out_channels, 1),
            nn.BatchNorm2d(out_channels, eps=BN_EPS),
        )
        self.out_channels = out_channels
        self.crop_pad = crop_pad
        self.roi_offset, self.roi_stride, self.mask_limit = roi_offset, roi_stride, mask_limit

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """N x 3 x S x S BGR 0-255 -> the Mixed_6e map (768 channels, 13 x 13 at 127, 33 x 33 at 287)."""
        x = self.Conv2d_2b_3x3(self.Conv2d_2a_3x3(self.Conv2d_1a_3x3(to_inception_input(x))))
        x = F.max_pool2d(x, kernel_size=3, stride=2)
        x = self.Conv2d_4a_3x3(self.Conv2d_3b_1x1(x))  # no second max-pool (pruned for tracking)
        for block in (self.Mixed_5b, self.Mixed_5c, self.Mixed_5d, self.Mixed_6a):
            x = block(x)
        for block in (self.Mixed_6b, self.Mixed_6c, self.Mixed_6d, self.Mixed_6e):
            x = block(x)
        return x

    def forward(self, x: torch.Tensor, roi: torch.Tensor | None = None) -> torch.Tensor:
        """Search crop (``roi`` None): cropped map; template crop with N x 4 ``roi``: masked map."""
        f = self.features(x)
        if roi is not None:
            mask = template_mask(
                roi, f.shape[-1], self.roi_offset, self.roi_stride, self.mask_limit, self.rounding
            )
            f = f * mask.to(f.device, f.dtype)
        elif self.crop_pad > 0:
            p = self.crop_pad
            f = f[:, :, p:-p, p:-p]
        return self.channel_reduce(f)


class GoogLeNetRound(GoogLeNet):
    """``googlenet``: the same network, box cells rounded (GOT-10k / LaSOT / TrackingNet configs)."""

    rounding = "round"
