"""Underwater image formation (method.md M7) with the vehicle's own lamps.

Per channel c, for a surface at distance d from the camera:

    I_c = J_c exp(-beta_c d) + B_c (1 - exp(-beta_c d)) + S_c(pixel, d)

- ``J_c = albedo_c * (E_ambient,c * (0.5 + 0.5 n_z) + sum_l E_l,c)``: ambient downwelling light
  (hemispherical, brighter on up-facing surfaces) plus each lamp's irradiance
  ``E_l = I_l spot(theta) max(n . l, 0) exp(-beta r_l) / r_l^2`` (inverse-square fall-off,
  Gaussian hot spot of the beam, attenuation on the lamp-to-surface leg);
- ``B_c``: veiling light of the ambient field (the M7 term);
- ``S_c(pixel, d)``: single-scattering backscatter of the lamps' beams into this pixel,
  integrated along the line of sight up to d (Henyey-Greenstein phase function). Lamps are
  rigid with the camera, so S is tabulated once per camera on a coarse pixel grid x log-distance
  (here) and looked up trilinearly at render time.

The per-pixel formation (and the lookup) is the C++ ray caster's (sim_cpp/src/raycast.cpp,
``Raycaster::shade``); this module holds the lamp geometry and builds the backscatter table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from hybrid_vio.sim.config import LightsConfig, WaterConfig

HG_G = 0.75  # forward-peaked scattering of turbid coastal water (Petzold-like)
D_MAX_M = 20.0
D_MIN_M = 0.05
N_D = 24


@dataclass
class Lamp:
    p_c: np.ndarray  # [3] lamp position in the camera frame
    axis_c: np.ndarray  # [3] beam direction in the camera frame


def _hg(cos_theta: torch.Tensor, g: float = HG_G) -> torch.Tensor:
    return (1 - g * g) / (4 * math.pi * (1 + g * g - 2 * g * cos_theta).clamp(min=1e-6) ** 1.5)


def spot(cos_off_axis: torch.Tensor, half_angle_deg: float) -> torch.Tensor:
    ang = torch.acos(cos_off_axis.clamp(-1.0, 1.0))
    return torch.exp(-((ang / math.radians(half_angle_deg)) ** 2))


def backscatter_table(
    rays_c: np.ndarray, lamps: list[Lamp], water: WaterConfig, lights: LightsConfig, stride: int = 8, n_steps: int = 160
) -> torch.Tensor:
    """[1, 3, N_D, h, w] cumulative lamp backscatter S(pixel, d) on a coarse pixel grid."""
    r = torch.as_tensor(rays_c[stride // 2 :: stride, stride // 2 :: stride], dtype=torch.float64)
    h, w = r.shape[:2]
    dirs = r / r.norm(dim=-1, keepdim=True)  # unit
    s = torch.logspace(math.log10(0.01), math.log10(D_MAX_M), n_steps, dtype=torch.float64)
    beta = torch.tensor(water.beta_per_m, dtype=torch.float64)
    x = dirs[:, :, None, :] * s[None, None, :, None]  # [h, w, S, 3]
    integrand = torch.zeros(h, w, n_steps, 3, dtype=torch.float64)
    col = torch.tensor(lights.colour_rgb, dtype=torch.float64)
    for lamp in lamps:
        L = x - torch.as_tensor(lamp.p_c)
        rl = L.norm(dim=-1).clamp(min=0.02)
        Ld = L / rl[..., None]
        sp = spot((Ld * torch.as_tensor(lamp.axis_c)).sum(-1), lights.cone_half_angle_deg)
        # scattering angle between the lamp's light and the direction back to the camera
        phase = _hg((Ld * -dirs[:, :, None, :]).sum(-1))
        e = lights.intensity * sp / rl**2
        integrand += (e * phase)[..., None] * col * torch.exp(-beta * (rl[..., None] + s[None, None, :, None]))
    integrand *= water.scatter_albedo * beta
    ds = torch.diff(s)
    cum = torch.cat(
        [
            torch.zeros(h, w, 1, 3, dtype=torch.float64),
            torch.cumsum(0.5 * (integrand[:, :, 1:] + integrand[:, :, :-1]) * ds[None, None, :, None], 2),
        ],
        2,
    )
    nodes = torch.logspace(math.log10(D_MIN_M), math.log10(D_MAX_M), N_D, dtype=torch.float64)
    idx = torch.searchsorted(s, nodes).clamp(1, n_steps - 1)
    s0, s1 = s[idx - 1], s[idx]
    a = ((nodes - s0) / (s1 - s0))[None, None, :, None]
    table = cum[:, :, idx - 1] * (1 - a) + cum[:, :, idx] * a  # [h, w, N_D, 3]
    return table.permute(3, 2, 0, 1)[None].float().contiguous()
