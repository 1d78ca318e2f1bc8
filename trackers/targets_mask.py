"""SiamMask's mask targets and loss (foolwood/SiamMask ``select_mask_logistic_loss``; pysot has none).

The RPN part of SiamMask trains with the SiamRPN++ targets and losses (:mod:`.targets`). The mask part:

* **label**: the search crop's object mask as +1 (target) / -1 (background), B x 1 x H x W;
* **positive locations**: the S x S cells where at least one anchor is positive (``weight`` 1), and only
  for pairs that carry a mask (no negatives, no box-only datasets);
* **windows**: for cell (r, c) the 127 x 127 window of the label starting at search pixel
  ((c, r) - base_size / 2) * stride: the template-sized window centred on that cell's anchor, the
  pixels the tracker's mask of that cell covers (:func:`~.siammask.mask_to_frame`). Outside the crop
  the label is background (-1);
* **loss**: the soft-margin (binary logistic) loss mean(log(1 + exp(-y x))) over every pixel of the
  windows of the positive cells, on the refined 127 x 127 logits (``SiamMaskModel(..., positions)``),
  or on the mask head's 63 x 63 coarse logits upsampled bilinearly (corners aligned) to 127.

foolwood unfolds the label without padding, which lines its windows up with the cells only when
base_size is 0 (its refine training: 143 search, 3 x 3 map); here the label is padded by
base_size / 2 * stride with background, the same windows for base_size 0 and the tracker's geometry
for base_size 8 (255 search, 25 x 25 map).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from nighttrack.errors import InputContractError

from .heads.mask import COARSE_SIZE, MASK_SIZE


def mask_label(mask: np.ndarray) -> np.ndarray:
    """A crop's object mask (H x W, bool or in [0, 1]) -> float32 1 x H x W, +1 where > 0.5, else -1."""
    return ((np.asarray(mask, np.float32) > 0.5) * 2.0 - 1.0)[None].astype(np.float32)


def mask_weight(label_cls: np.ndarray, has_mask: bool = True) -> np.ndarray:
    """Anchor labels A x S x S (1 / 0 / -1) -> 1 x S x S float32: 1 where any anchor is positive; all 0
    when the pair has no mask (a negative pair, a box-only dataset)."""
    out = (label_cls.max(axis=0, keepdims=True) == 1).astype(np.float32)
    return out if has_mask else np.zeros_like(out)


def mask_positions(weight: torch.Tensor) -> torch.Tensor:
    """B x 1 x S x S (or B x S x S) weights -> K x 3 int64 (batch, row, col) of the cells with weight 1,
    in (batch, row, col) order: the ``positions`` for the refine and the row order of the loss."""
    w = weight.reshape(weight.shape[0], weight.shape[-2], weight.shape[-1])
    return torch.nonzero(w == 1)


def mask_windows(
    label: torch.Tensor, output_size: int, stride: int = 8, exemplar_size: int = MASK_SIZE, base_size: int = 8
) -> torch.Tensor:
    """The label window of every cell: B x 1 x H x W (+1 / -1) -> (B * S * S) x exemplar_size^2.

    Rows run (batch, row, col); window (r, c) starts at search pixel ((r, c) - base_size / 2) * stride;
    outside the crop it is -1.

    Raises:
        InputContractError: the label does not give ``output_size`` windows per side.
    """
    pad = base_size // 2 * stride
    padded = F.pad(label.float(), [pad] * 4, value=-1.0)
    side = (padded.shape[-1] - exemplar_size) // stride + 1
    if side != output_size or (padded.shape[-2] - exemplar_size) // stride + 1 != output_size:
        raise InputContractError(
            f"mask label {label.shape[-2]}x{label.shape[-1]} gives {side} windows per side (stride {stride}, "
            f"exemplar {exemplar_size}, base_size {base_size}); the score map has {output_size}"
        )
    win = F.unfold(padded, (exemplar_size, exemplar_size), stride=stride)  # B x ex^2 x S*S
    return win.transpose(1, 2).reshape(-1, exemplar_size * exemplar_size)


def iou_measure(pred: torch.Tensor, label: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Mean IoU of (logit >= 0) against (label == 1) over rows, and the fractions of rows above 0.5 and 0.7
    (a row with an empty union counts as IoU 0)."""
    p, t = pred >= 0, label == 1
    inter = (p & t).sum(dim=1).float()
    union = (p | t).sum(dim=1).float()
    iou = torch.where(union > 0, inter / union.clamp(min=1), torch.zeros_like(inter))
    return iou.mean(), (iou > 0.5).float().mean(), (iou > 0.7).float().mean()


def select_mask_logistic_loss(
    pred: torch.Tensor,
    label: torch.Tensor,
    weight: torch.Tensor,
    stride: int = 8,
    base_size: int = 8,
    exemplar_size: int = MASK_SIZE,
    coarse_size: int = COARSE_SIZE,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Soft-margin loss of the mask logits of the positive cells, and the IoU measures.

    Args:
        pred: either the mask head's coarse logits B x coarse_size^2 x S x S (upsampled bilinearly,
            corners aligned, to exemplar_size), or refined logits K x exemplar_size^2 at the K positive
            cells in :func:`mask_positions` order.
        label: B x 1 x H x W, +1 target / -1 background (:func:`mask_label`), H x W the search crop.
        weight: B x 1 x S x S, 1 at the positive cells (:func:`mask_weight`).

    Returns:
        (loss, mean IoU, fraction of IoU > 0.5, fraction of IoU > 0.7); all zero (the loss still in the
        graph) when no cell is positive.
    """
    flat = weight.reshape(-1)
    pos = torch.nonzero(flat == 1).reshape(-1)
    if pos.numel() == 0:
        zero = pred.sum() * 0.0
        return zero, zero.detach(), zero.detach(), zero.detach()
    s = weight.shape[-1]
    if pred.dim() == 4:
        coarse = pred.permute(0, 2, 3, 1).reshape(-1, 1, coarse_size, coarse_size)[pos]
        up = F.interpolate(coarse, size=(exemplar_size, exemplar_size), mode="bilinear", align_corners=True)
        logits = up.reshape(-1, exemplar_size * exemplar_size)
    else:
        logits = pred
    if logits.shape[0] != pos.numel():
        raise InputContractError(f"mask logits: {logits.shape[0]} rows for {pos.numel()} positive cells")
    windows = mask_windows(label, s, stride, exemplar_size, base_size)[pos]
    loss = F.soft_margin_loss(logits.float(), windows)
    iou, iou5, iou7 = iou_measure(logits.detach(), windows)
    return loss, iou, iou5, iou7
