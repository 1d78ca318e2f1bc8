"""Heads: pysot's depthwise RPN (single and multi-level), SiamMask's mask heads and SiamCAR's CAR head."""

from .car import CARHead
from .mask import MaskCorr, Refine
from .rpn import DepthwiseRPN, DepthwiseXCorr, MultiRPN

__all__ = ["CARHead", "DepthwiseRPN", "DepthwiseXCorr", "MaskCorr", "MultiRPN", "Refine"]
