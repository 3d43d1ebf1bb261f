"""Readers, writers and converters of recordings (docs/datasets.md)."""

from hybrid_vio.io.open_sequence import KINDS, open_sequence

__all__ = ["KINDS", "open_sequence"]
