"""Heads: pysot's depthwise RPN (single and multi-level) and SiamCAR's CAR head."""

from .car import CARHead
from .rpn import DepthwiseRPN, DepthwiseXCorr, MultiRPN

__all__ = ["CARHead", "DepthwiseRPN", "DepthwiseXCorr", "MultiRPN"]
