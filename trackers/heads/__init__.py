"""Heads: pysot's depthwise RPN (single and multi-level), SiamCAR's CAR head, SiamGAT's graph attention."""

from .car import CARHead
from .gat import GraphAttentionUnion
from .rpn import DepthwiseRPN, DepthwiseXCorr, MultiRPN

__all__ = ["CARHead", "DepthwiseRPN", "DepthwiseXCorr", "GraphAttentionUnion", "MultiRPN"]
