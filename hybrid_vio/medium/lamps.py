"""The vehicle's own lamps as its calibration knows them: their poses in each camera's frame
(the rig's kinematics), beam pattern, intensity and colour. Two uses:

- the lamps' backscatter into a pixel, integrated along its line of sight to the surface
  (subtracted before M8: the veil the lamps add, which no distance-only model separates);
- the lamps' irradiance at a surface point with a normal (spot, Lambert, inverse square,
  attenuation on the lamp-to-surface leg): the part of the true radiance that moves with the
  vehicle, so a reconstruction can predict it for a view it did not see.

The water's beta and scatter albedo are the medium's (a fit or the truth), not calibration. The
formation is method.md M7 with lamps as in hybrid_vio.sim.water, whose beam pattern and
backscatter integral are reused here (read-only) so the two cannot drift apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STRIDE = 4  # pixels between the backscatter integral's samples


@dataclass(frozen=True)
class LampRig:
    """Lamps of one camera: positions and beam axes in its optical frame."""

    p_c: np.ndarray  # [L, 3]
    axis_c: np.ndarray  # [L, 3] unit
    intensity: float  # on-axis radiant intensity at 1 m (linear units)
    cone_half_angle_deg: float  # hot spot falls to 1/e at this angle
    colour_rgb: tuple[float, float, float]


def lamp_rigs(world) -> list[LampRig]:
    """Per camera of a simulated world: its lamps from the rig's kinematics and lights config."""
    lights = world.scene.lights
    rigs = []
    for link in world.kin.camera_links:
        T_c_b = np.linalg.inv(world.kin.T_b(link))
        Ts = [T_c_b @ world.kin.T_b(lamp) for lamp in world.kin.light_links]
        p = np.array([T[:3, 3] for T in Ts]).reshape(-1, 3)
        ax = np.array([T[:3, 2] for T in Ts]).reshape(-1, 3)
        rigs.append(LampRig(p, ax, float(lights.intensity), float(lights.cone_half_angle_deg), tuple(lights.colour_rgb)))
    return rigs


def lamp_irradiance(rig: LampRig, p_c: np.ndarray, n_c: np.ndarray, beta_per_m) -> np.ndarray:
    """[N, 3] irradiance of the lamps at points ``p_c`` [N, 3] with unit normals ``n_c`` [N, 3]
    (camera frame): sum over lamps of I spot max(-l.n, 0) e^{-beta r} / r^2 times the colour."""
    beta = np.asarray(beta_per_m, dtype=np.float64)
    out = np.zeros((len(p_c), 3))
    for p_l, ax in zip(rig.p_c, rig.axis_c):
        L = p_c - p_l
        r = np.maximum(np.linalg.norm(L, axis=1), 0.03)
        Ld = L / r[:, None]
        lam = np.maximum(-(Ld * n_c).sum(1), 0.0)
        ang = np.arccos(np.clip(Ld @ ax, -1.0, 1.0)) / math.radians(rig.cone_half_angle_deg)
        e = rig.intensity * np.exp(-(ang**2)) * lam / r**2
        out += e[:, None] * np.asarray(rig.colour_rgb) * np.exp(-beta[None] * r[:, None])
    return out


def _upsample(planes: np.ndarray, H: int, W: int) -> np.ndarray:
    """[h, w, C] values at pixel centres STRIDE // 2 + STRIDE i -> [H, W, C], bilinear, edges held."""
    h, w = planes.shape[:2]
    ys = np.clip((np.arange(H) - STRIDE // 2) / STRIDE, 0, h - 1)
    xs = np.clip((np.arange(W) - STRIDE // 2) / STRIDE, 0, w - 1)
    y0, x0 = np.floor(ys).astype(int), np.floor(xs).astype(int)
    y1, x1 = np.minimum(y0 + 1, h - 1), np.minimum(x0 + 1, w - 1)
    wy, wx = (ys - y0)[:, None, None], (xs - x0)[None, :, None]
    top = planes[y0][:, x0] * (1 - wx) + planes[y0][:, x1] * wx
    bot = planes[y1][:, x0] * (1 - wx) + planes[y1][:, x1] * wx
    return top * (1 - wy) + bot * wy


def lamp_backscatter(rig: LampRig, rays_c: np.ndarray, dist_m: np.ndarray, beta_per_m, scatter_albedo: float) -> np.ndarray:
    """[H, W, 3] backscatter of the lamps into pixels with rays ``rays_c`` [H, W, 3] (z = 1) up
    to the line-of-sight distances ``dist_m`` [H, W] (NaN -> NaN), by the single-scattering
    integral of hybrid_vio.sim.water, tabulated per pixel in log distance."""
    from hybrid_vio.sim.config import LightsConfig, WaterConfig
    from hybrid_vio.sim.water import D_MAX_M, D_MIN_M, N_D, Lamp, backscatter_table

    water = WaterConfig(tuple(float(b) for b in beta_per_m), (0.0, 0.0, 0.0), 0.0, (0.0, 0.0, 0.0), 0.0, float(scatter_albedo))
    lights = LightsConfig(rig.intensity, rig.cone_half_angle_deg, tuple(rig.colour_rgb))
    lamps = [Lamp(p, a) for p, a in zip(rig.p_c, rig.axis_c)]
    # the integral is smooth across pixels: on a grid of every STRIDE-th pixel, then bilinear
    # (as the ray caster does with its 8-pixel grid)
    coarse = backscatter_table(rays_c, lamps, water, lights, stride=STRIDE)[0].numpy()  # [3, N_D, h, w]
    H, W = dist_m.shape
    planes = coarse.reshape(-1, *coarse.shape[2:]).transpose(1, 2, 0)
    table = _upsample(planes, H, W).transpose(2, 0, 1).reshape(3, N_D, H, W).astype(np.float64)
    # the ray caster's lookup: linear in log distance between the table's nodes
    iz = np.log(np.clip(np.nan_to_num(dist_m, nan=D_MIN_M), D_MIN_M, D_MAX_M) / D_MIN_M) / math.log(D_MAX_M / D_MIN_M) * N_D - 0.5
    iz = np.clip(iz, 0.0, N_D - 1.0)
    z0 = np.floor(iz).astype(int)
    z1 = np.minimum(z0 + 1, N_D - 1)
    w = iz - z0
    rows, cols = np.indices(dist_m.shape)
    out = (1 - w)[None] * table[:, z0, rows, cols] + w[None] * table[:, z1, rows, cols]
    out = out.transpose(1, 2, 0)
    out[~np.isfinite(dist_m)] = np.nan
    return out
