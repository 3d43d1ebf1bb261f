"""Deterministic procedural noise in torch (value noise, fBm) for textures and relief.

Every function takes a seeded ``torch.Generator``; bicubic upsampling of random lattices is a
pure function of them, so the same seed gives the same bytes.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F


def value_noise(h: int, w: int, cell_px: float, gen: torch.Generator) -> torch.Tensor:
    """[h, w] smooth noise in about [-1, 1] with features of ``cell_px`` pixels."""
    gh, gw = max(2, int(math.ceil(h / cell_px)) + 3), max(2, int(math.ceil(w / cell_px)) + 3)
    lattice = torch.rand(1, 1, gh, gw, generator=gen) * 2.0 - 1.0
    out = F.interpolate(lattice, size=(int(round(gh * cell_px)), int(round(gw * cell_px))), mode="bicubic", align_corners=False)
    off = int(cell_px)  # skip one cell: bicubic borders are biased
    return out[0, 0, off : off + h, off : off + w].contiguous()


def fbm(h: int, w: int, cell_px: float, octaves: int, gen: torch.Generator, persistence: float = 0.5) -> torch.Tensor:
    """Fractal sum of value noise, normalised to about unit amplitude."""
    out = torch.zeros(h, w)
    amp, total, cell = 1.0, 0.0, cell_px
    for _ in range(octaves):
        if cell < 1.0:
            break
        out += amp * value_noise(h, w, cell, gen)
        total += amp
        amp *= persistence
        cell /= 2.0
    return out / max(total, 1e-9)
