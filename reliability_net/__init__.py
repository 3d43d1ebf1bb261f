"""Learned reliability weight w = f(evidence) of method.md (M3), trainable on a CPU."""

from reliability_net.model import EVIDENCE_FEATURES, ReliabilityNet

__all__ = ["EVIDENCE_FEATURES", "ReliabilityNet"]
