"""Heads: pysot's depthwise RPN (single and multi-level), SiamMask's mask heads, SiamCAR's CAR head,
SiamGAT's graph attention."""

from .car import CARHead
from .gat import GraphAttentionUnion
from .mask import MaskCorr, Refine
from .rpn import DepthwiseRPN, DepthwiseXCorr, MultiRPN

__all__ = [
    "CARHead",
    "DepthwiseRPN",
    "DepthwiseXCorr",
    "GraphAttentionUnion",
    "MaskCorr",
    "MultiRPN",
    "Refine",
]
