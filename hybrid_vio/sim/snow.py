"""Marine snow: particles fixed in the world (a periodic 4 m cell, so they stay put as the
vehicle moves, like real suspended matter), lit by the lamps and the ambient light, drawn as
soft splats whose size grows when out of focus near the lens. They are what a tracker must
learn to reject: bright, moving relative to the floor, close to the camera.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

from hybrid_vio.sim.camera import project
from hybrid_vio.sim.water import spot

CELL_M = 4.0


class MarineSnow:
    def __init__(self, density_per_m3: float, seed: int) -> None:
        rng = np.random.default_rng([seed, 99])
        n = int(round(density_per_m3 * CELL_M ** 3))
        self.p_cell = rng.uniform(0.0, CELL_M, (n, 3))
        self.size_m = rng.uniform(0.0007, 0.003, n)
        self.brightness = rng.uniform(0.4, 1.0, n)

    def points_near(self, p_w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if len(self.p_cell) == 0:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
        base = np.floor(p_w / CELL_M) * CELL_M
        offs = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)]) * CELL_M
        pts = (self.p_cell[None] + (base + offs)[:, None]).reshape(-1, 3)
        keep = np.linalg.norm(pts - p_w, axis=1) < CELL_M
        return pts[keep], np.tile(self.size_m, 27)[keep], np.tile(self.brightness, 27)[keep]

    def render(self, cam, T_w_c: np.ndarray, lamps, lights, water, ambient_on: float, lamps_on: float,
               depth: torch.Tensor) -> torch.Tensor:
        """[3, H, W] linear radiance of the particles in front of the scene."""
        H, W = cam.height, cam.width
        out = np.zeros((2, 3, H, W), dtype=np.float32)  # sharp, defocused layers
        pts, size, bright = self.points_near(T_w_c[:3, 3])
        if len(pts):
            T_c_w = np.linalg.inv(T_w_c)
            pc = pts @ T_c_w[:3, :3].T + T_c_w[:3, 3]
            uv, front = project(cam, pc)
            z = pc[:, 2]
            ui, vi = np.floor(uv[:, 0]).astype(np.int64), np.floor(uv[:, 1]).astype(np.int64)
            ok = front & (z > 0.12) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
            pc, z, ui, vi, size, bright = pc[ok], z[ok], ui[ok], vi[ok], size[ok], bright[ok]
            occl = depth.numpy()[vi, ui]
            vis = z < occl
            pc, z, ui, vi, size, bright = pc[vis], z[vis], ui[vis], vi[vis], size[vis], bright[vis]
            beta = np.array(water.beta_per_m)
            r = np.linalg.norm(pc, axis=1)
            E = ambient_on * 0.6 * np.array(water.ambient_rgb)[None] * np.ones((len(r), 1))
            for lamp in lamps:
                L = pc - lamp.p_c
                rl = np.linalg.norm(L, axis=1)
                sp = spot(torch.as_tensor((L / rl[:, None]) @ lamp.axis_c), lights.cone_half_angle_deg).numpy()
                E = E + lamps_on * lights.intensity * (sp / rl ** 2)[:, None] * np.exp(-beta[None] * rl[:, None])
            # radiance scales with the particle's solid angle over the pixel's
            px_area = (size * cam.fx / z) ** 2
            rad = E * bright[:, None] * 0.6 * np.minimum(px_area, 1.0)[:, None] * np.exp(-beta[None] * r[:, None])
            layer = (z < 0.5).astype(np.int64)
            energy = rad * np.maximum(px_area, 1.0)[:, None]
            # bilinear splat (sub-pixel positions, anti-aliased); near ones are blurred below
            # pixel centres are at integer coordinates (as in project()): weights in [0, 1)
            fu, fv = uv[ok][vis, 0] - ui, uv[ok][vis, 1] - vi
            for du, dv, wgt in ((0, 0, (1 - fu) * (1 - fv)), (1, 0, fu * (1 - fv)), (0, 1, (1 - fu) * fv),
                                (1, 1, fu * fv)):
                uu, vv = np.clip(ui + du, 0, W - 1), np.clip(vi + dv, 0, H - 1)
                for c in range(3):
                    np.add.at(out[:, c], (layer, vv, uu), (energy[:, c] * wgt).astype(np.float32))
        t = torch.from_numpy(out)
        sharp = t[0]
        # defocused near particles: blur at quarter resolution (pooling and upsampling keep the energy)
        small = F.avg_pool2d(t[1][None], 4, ceil_mode=True)
        soft = F.interpolate(_blur(small[0], 0.75)[None], scale_factor=4, mode="bilinear", align_corners=False)
        return sharp + soft[0, :, :H, :W]


def _blur(img: torch.Tensor, sigma: float) -> torch.Tensor:
    if not bool(img.any()):
        return img
    k = int(math.ceil(3 * sigma)) * 2 + 1
    x = torch.arange(k, dtype=torch.float32) - k // 2
    g = torch.exp(-x ** 2 / (2 * sigma ** 2))
    g = g / g.sum()
    c = img.shape[0]
    y = F.conv2d(img[None], g.view(1, 1, 1, k).expand(c, 1, 1, k), padding=(0, k // 2), groups=c)
    y = F.conv2d(y, g.view(1, 1, k, 1).expand(c, 1, k, 1), padding=(k // 2, 0), groups=c)
    return y[0]
