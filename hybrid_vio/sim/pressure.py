"""Pressure sensor: hydrostatic pressure at the body origin plus white noise.

p = p_surface + rho g (z_surface - z_b) + n,  n ~ N(0, noise_pa^2); the depth column is the
depth a sensor driver would report from that pressure (so both columns agree).
"""

from __future__ import annotations

import numpy as np

from hybrid_vio.conventions import GRAVITY_MPS2
from hybrid_vio.data.messages import PressureSample
from hybrid_vio.sim.config import PressureSimConfig
from hybrid_vio.sim.imu import sample_offsets_ns
from hybrid_vio.sim.trajectory import SmoothTrajectory


def synthesize_pressure(
    traj: SmoothTrajectory, cfg: PressureSimConfig, surface_z_m: float, t0_ns: int, rng: np.random.Generator
) -> list[PressureSample]:
    off = sample_offsets_ns(traj.duration_s, cfg.rate_hz)[:-1]
    z = traj.position(off * 1e-9)[:, 2]
    depth_true = surface_z_m - z
    rho_g = cfg.water_density_kgpm3 * GRAVITY_MPS2
    pa = cfg.surface_pressure_pa + rho_g * depth_true + rng.normal(0.0, cfg.noise_pa, len(off))
    depth = (pa - cfg.surface_pressure_pa) / rho_g
    return [PressureSample(int(t0_ns + o), float(p), float(d)) for o, p, d in zip(off, pa, depth)]
