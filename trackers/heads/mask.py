"""SiamMask's mask branch (pysot ``MaskCorr`` and ``Refine``; trackers.md §2.7).

* :class:`MaskCorr` is a :class:`~.rpn.DepthwiseXCorr` with 63 x 63 = 3969 outputs per location. The
  tracker only uses its **correlation feature** (B x 256 x S x S, before ``head``), which feeds the
  refine module; ``head`` (the 3969 coarse mask logits) is trained but not needed at tracking.
* :class:`Refine` turns the correlation feature at one location, plus the search crop's stem,
  layer1 and layer2 maps around it, into a 127 x 127 mask (logits): a 15 x 15 deconvolution, then
  three stages of "horizontal" (``h2``, ``h1``, ``h0``, on the upsampled mask) plus "vertical"
  (``v2``, ``v1``, ``v0``, on the backbone windows) convs, each followed by a ``post`` conv and a
  nearest-neighbour upsampling to 31, 61 and 127.

Windows: for location (row r, col c) of the S x S map the refine reads, with zero padding, the
61 x 61 stem window at (4r, 4c) of the stem padded by 16, the 31 x 31 layer1 window at (2r, 2c) padded
by 8 and the 15 x 15 layer2 window at (r, c) padded by 4. Its 127 x 127 output covers the search-crop
pixels [8c - 32, 8c + 95) x [8r - 32, 8r + 95) (the template-sized window centred on that location's
anchor). Keys: ``refine_head.{v0,v1,v2,h0,h1,h2}.{0,2}.*``, ``deconv``, ``post0..2`` (official).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ..xcorr import xcorr_depthwise
from .rpn import DepthwiseXCorr

#: Side of the coarse mask of ``MaskCorr.head`` (63 x 63 = 3969 channels).
COARSE_SIZE = 63
#: Side of the refined mask (pysot ``TRACK.MASK_OUTPUT_SIZE``), equal to the exemplar size.
MASK_SIZE = 127
#: (pad, window side, step) per backbone level read by the refine: stem, layer1, layer2.
WINDOWS = ((16, 61, 4), (8, 31, 2), (4, 15, 1))
#: Sizes the three refine stages upsample to (hard-coded in the official module).
UPSAMPLE = (31, 61, MASK_SIZE)


class MaskCorr(DepthwiseXCorr):
    """pysot's ``MaskCorr``: a DepthwiseXCorr whose forward also returns the correlation feature."""

    def correlation(self, kernel: torch.Tensor, search: torch.Tensor) -> torch.Tensor:
        """The depthwise correlation of the adapted search and template features (B x C x S x S)."""
        return xcorr_depthwise(self.conv_search(search), kernel)

    def forward(self, z: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:  # type: ignore[override]
        """Coarse mask logits B x 3969 x S x S and the correlation feature B x C x S x S."""
        corr = self.correlation(self.kernel(z), x)
        return self.head(corr), corr


def _block(cin: int, mid: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, mid, 3, padding=1),
        nn.ReLU(inplace=True),
        nn.Conv2d(mid, cout, 3, padding=1),
        nn.ReLU(inplace=True),
    )


def refine_windows(
    features: Sequence[torch.Tensor], corr: torch.Tensor, positions: torch.Tensor
) -> tuple[list[torch.Tensor], torch.Tensor]:
    """The backbone windows and correlation vectors the refine reads at each position.

    Args:
        features: the search crop's stem, layer1 and layer2 maps (B x C_k x H_k x W_k).
        corr: the mask correlation feature, B x C x S x S.
        positions: N x 3 int64 (batch, row, col) on the S x S map.

    Returns:
        ([N x C_0 x 61 x 61, N x C_1 x 31 x 31, N x C_2 x 15 x 15], N x C x 1 x 1).
    """
    b, r, c = positions[:, 0], positions[:, 1], positions[:, 2]
    windows = []
    for f, (pad, side, step) in zip(features, WINDOWS):
        padded = F.pad(f, [pad] * 4)
        windows.append(
            torch.stack(
                [
                    padded[bi, :, step * ri : step * ri + side, step * ci : step * ci + side]
                    for bi, ri, ci in zip(b.tolist(), r.tolist(), c.tolist())
                ]
            )
        )
    vectors = corr[b, :, r, c][:, :, None, None]
    return windows, vectors


class Refine(nn.Module):
    """pysot's ``Refine`` (SiamMask sharp): windows + correlation vector -> N x 127^2 mask logits.

    Args:
        in_channels: channels of the stem, layer1 and layer2 maps (64, 256, 512 official).
        corr_channels: channels of the correlation feature (256 official).
        width_mult: scales the module's own widths (1.0 official; the narrow test networks use less).
    """

    def __init__(
        self, in_channels: Sequence[int] = (64, 256, 512), corr_channels: int = 256, width_mult: float = 1.0
    ):
        super().__init__()

        def w(n: int) -> int:
            return max(1, int(n * width_mult))

        c0, c1, c2 = in_channels
        self.v0 = _block(c0, w(16), w(4))
        self.v1 = _block(c1, w(64), w(16))
        self.v2 = _block(c2, w(128), w(32))
        self.h2 = _block(w(32), w(32), w(32))
        self.h1 = _block(w(16), w(16), w(16))
        self.h0 = _block(w(4), w(4), w(4))
        self.deconv = nn.ConvTranspose2d(corr_channels, w(32), 15, 15)
        self.post0 = nn.Conv2d(w(32), w(16), 3, padding=1)
        self.post1 = nn.Conv2d(w(16), w(4), 3, padding=1)
        self.post2 = nn.Conv2d(w(4), 1, 3, padding=1)

    def forward(
        self, features: Sequence[torch.Tensor], corr: torch.Tensor, positions: torch.Tensor
    ) -> torch.Tensor:
        """Mask logits N x 127^2 (row-major 127 x 127) at N positions (batch, row, col)."""
        (p0, p1, p2), p3 = refine_windows(features, corr, positions)
        out = self.deconv(p3)
        out = self.post0(F.interpolate(self.h2(out) + self.v2(p2), size=(UPSAMPLE[0],) * 2, mode="nearest"))
        out = self.post1(F.interpolate(self.h1(out) + self.v1(p1), size=(UPSAMPLE[1],) * 2, mode="nearest"))
        out = self.post2(F.interpolate(self.h0(out) + self.v0(p0), size=(UPSAMPLE[2],) * 2, mode="nearest"))
        return out.reshape(-1, MASK_SIZE * MASK_SIZE)
