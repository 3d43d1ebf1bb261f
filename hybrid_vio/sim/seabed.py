"""The sea floor: a height field with relief and a procedural albedo texture (linear RGB
reflectance), with weak-texture stretches (featureless silt) and repetitive ones (pool tiles).

The floor spans [0, sx] x [0, sy] in the world (z up, mean height 0). Height is stored with its
gradient so the renderer can intersect rays by Newton steps and shade with exact normals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from hybrid_vio.sim.config import SeabedConfig
from hybrid_vio.sim.noise import fbm, value_noise

HEIGHT_CELL_M = 0.04


@dataclass
class Seabed:
    size_m: tuple[float, float]
    height: torch.Tensor  # [1, 3, Hh, Wh]: h, dh/dx, dh/dy over the region (row = y, col = x)
    albedo: list[torch.Tensor]  # mip levels [1, 3, H, W] (row = y, col = x), linear reflectance
    texel_m: float
    wall: torch.Tensor | None  # [1, 3, h, w] wrap-around concrete texture, 1 texel = wall_texel_m
    wall_texel_m: float
    walls_height_m: float

    def height_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Floor height (m) at world xy [..., 2] (for placing animals)."""
        return sample_grid(self.height, xy, self.size_m)[..., 0]


def sample_grid(grid: torch.Tensor, xy: torch.Tensor, size_m: tuple[float, float]) -> torch.Tensor:
    """Bilinear lookup of a [1, C, H, W] map covering [0, sx] x [0, sy] at world xy [..., 2]."""
    shape = xy.shape[:-1]
    g = torch.stack([xy[..., 0] / size_m[0] * 2.0 - 1.0, xy[..., 1] / size_m[1] * 2.0 - 1.0], dim=-1)
    out = F.grid_sample(grid, g.reshape(1, 1, -1, 2).to(grid.dtype), mode="bilinear", padding_mode="border", align_corners=False)
    return out[0, :, 0].T.reshape(*shape, grid.shape[1])


def _relief(cfg: SeabedConfig, gen: torch.Generator) -> torch.Tensor:
    sx, sy = cfg.size_m
    w, h = int(math.ceil(sx / HEIGHT_CELL_M)), int(math.ceil(sy / HEIGHT_CELL_M))
    z = cfg.relief_m * fbm(h, w, 2.5 / HEIGHT_CELL_M, 4, gen, 0.45)
    if cfg.texture == "harbour":  # scattered boulders and a rubble berm
        # smooth (C1) mounds: no slope kinks, slopes below ~0.6 so rays meet them cleanly
        rocks = value_noise(h, w, 1.0 / HEIGHT_CELL_M, gen)
        z = z + 0.9 * torch.clamp(rocks - 0.45, min=0.0) ** 2
    # the gradient by central differences on the grid: normals consistent with bilinear h
    zp = F.pad(z[None, None], (1, 1, 1, 1), mode="replicate")[0, 0]
    dzdx = (zp[1:-1, 2:] - zp[1:-1, :-2]) / (2 * HEIGHT_CELL_M)
    dzdy = (zp[2:, 1:-1] - zp[:-2, 1:-1]) / (2 * HEIGHT_CELL_M)
    return torch.stack([z, dzdx, dzdy])[None]


def _mix(a: torch.Tensor, b: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
    return a * (1 - m) + b * m


def _colour(rgb, h: int, w: int) -> torch.Tensor:
    return torch.tensor(rgb, dtype=torch.float32).view(3, 1, 1).expand(3, h, w)


def _texture(cfg: SeabedConfig, gen: torch.Generator) -> torch.Tensor:
    sx, sy = cfg.size_m
    t = cfg.texel_m
    w, h = int(math.ceil(sx / t)), int(math.ceil(sy / t))
    ys = (torch.arange(h, dtype=torch.float32) + 0.5) * t
    xs = (torch.arange(w, dtype=torch.float32) + 0.5) * t
    Y, X = torch.meshgrid(ys, xs, indexing="ij")
    coarse = fbm(h, w, 3.0 / t, 5, gen)  # metre-scale patches of colour
    fine = fbm(h, w, 0.03 / t, 3, gen)  # grains, centimetre scale
    if cfg.texture == "tiles":
        # identical square tiles with grout: a repetitive pattern (HAUD-like pool)
        u, v = (X / cfg.tile_m) % 1.0, (Y / cfg.tile_m) % 1.0
        grout = ((u < 0.04) | (v < 0.04)).float()
        tile = _colour((0.62, 0.72, 0.74), h, w) * (1 + 0.04 * fine)
        tex = _mix(tile, _colour((0.30, 0.36, 0.38), h, w), grout)
        lane = ((Y % 2.5) > 2.25).float() * ((X % 1.0) > 0.1).float()  # dark lane lines every 2.5 m
        tex = _mix(tex, _colour((0.06, 0.08, 0.16), h, w), lane * (1 - grout))
        stain = torch.clamp(coarse, 0, 1) * 0.25  # algae film, low frequency
        tex = _mix(tex, _colour((0.30, 0.38, 0.22), h, w), stain)
        return tex[None]
    if cfg.texture == "sand":
        base, alt, silt = (0.52, 0.47, 0.36), (0.40, 0.37, 0.30), (0.46, 0.43, 0.35)
    elif cfg.texture == "mud":
        base, alt, silt = (0.30, 0.27, 0.20), (0.22, 0.21, 0.17), (0.27, 0.25, 0.20)
    else:  # harbour: dark mud, shell hash, rubble
        base, alt, silt = (0.26, 0.25, 0.21), (0.18, 0.18, 0.16), (0.24, 0.23, 0.20)
    tex = _mix(_colour(base, h, w), _colour(alt, h, w), torch.clamp(0.5 + 1.5 * coarse, 0, 1))
    # sand ripples: wave crests perpendicular to a slowly turning direction
    ang = 0.6 + 0.8 * fbm(h, w, 6.0 / t, 2, gen)
    phase = (X * torch.cos(ang) + Y * torch.sin(ang)) / 0.09 * 2 * math.pi + 4.0 * coarse
    ripple = torch.sin(phase) * (0.10 if cfg.texture == "sand" else 0.04)
    grains = 0.30 * fine + 0.16 * value_noise(h, w, 0.008 / t + 1.0, gen)
    tex = tex * (1.0 + ripple + grains)[None]
    # pebbles and shell fragments: sparse bright/dark blobs at 1-3 cm
    blobs = value_noise(h, w, 0.012 / t + 1.0, gen)
    tex = _mix(tex, tex * 0.55, torch.clamp((blobs - 0.72) * 8, 0, 1)[None].expand_as(tex))
    tex = _mix(tex, tex * 1.35, torch.clamp((-blobs - 0.75) * 8, 0, 1)[None].expand_as(tex))
    if cfg.texture == "harbour":  # rubble, shell hash and dark holes: a high-contrast floor
        rubble = value_noise(h, w, 0.05 / t + 1.0, gen)
        tex = tex * (1.0 + 0.9 * torch.clamp(rubble - 0.35, min=0) * 2.5 - 0.6 * torch.clamp(-rubble - 0.4, min=0) * 2.5)[None]
    # weak texture: silt veneer over a share of the floor, almost featureless
    if cfg.weak_texture_fraction > 0:
        m = fbm(h, w, 4.0 / t, 3, gen)
        thr = torch.quantile(m.flatten()[::97], 1.0 - cfg.weak_texture_fraction)
        mask = torch.clamp((m - thr) * 8.0, 0, 1)
        smooth = _colour(silt, h, w) * (1.0 + 0.03 * fine)
        tex = _mix(tex, smooth, mask[None])
    return torch.clamp(tex, 0.0, 1.0)[None]


def _wall_texture(gen: torch.Generator, texel_m: float) -> torch.Tensor:
    n = int(2.0 / texel_m)  # a 2 m wrap-around panel
    c = fbm(n, n, 0.5 / texel_m, 4, gen)
    f = fbm(n, n, 0.02 / texel_m, 2, gen)
    tex = _colour((0.45, 0.46, 0.44), n, n) * (1 + 0.15 * c + 0.12 * f)[None]
    seam = (torch.arange(n) % int(1.0 / texel_m) < 2).float()  # formwork seams every metre
    tex = tex * (1 - 0.35 * seam[None, :, None] - 0.35 * seam[None, None, :])
    return torch.clamp(tex, 0, 1)[None]


def make_seabed(cfg: SeabedConfig, seed: int, texture: bool = True) -> Seabed:
    """The floor of a scene; ``texture=False`` skips the albedo (inertial-only runs): the
    relief is drawn first, so heights (and the animals resting on them) are the same."""
    gen = torch.Generator().manual_seed(int(seed) * 7919 + 1)
    height = _relief(cfg, gen)
    if not texture:
        return Seabed(tuple(cfg.size_m), height, [], cfg.texel_m, None, 0.01, cfg.walls_height_m)
    tex = _texture(cfg, gen)
    levels = [tex]
    for _ in range(3):  # mip pyramid against aliasing of far texture
        levels.append(F.avg_pool2d(levels[-1], 2, ceil_mode=True))
    wall_texel = 0.01
    wall = _wall_texture(gen, wall_texel) if cfg.walls_height_m > 0 else None
    return Seabed(tuple(cfg.size_m), height, levels, cfg.texel_m, wall, wall_texel, cfg.walls_height_m)
