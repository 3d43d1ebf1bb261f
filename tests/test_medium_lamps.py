"""The vehicle's lamp model (hybrid_vio.medium.lamps) against the simulator's C++ ray caster on
a flat floor: the lamps' irradiance is what the kernel shades with, and the lamp-aware M8
(backscatter off, then M7 inverted) turns the kernel's underwater image into its true radiance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid_vio.medium.lamps import LampRig, lamp_backscatter, lamp_irradiance
from hybrid_vio.medium.model import ChannelFit
from hybrid_vio.reconstruct.views import correct
from hybrid_vio.sim.config import LightsConfig, WaterConfig
from hybrid_vio.sim.kernels import native as _native
from hybrid_vio.sim.water import D_MAX_M, D_MIN_M, Lamp, backscatter_table

W, H, F = 48, 40, 60.0
BETA, VEIL, AMB, ALB = (0.8, 0.17, 0.3), (0.03, 0.40, 0.20), (0.075, 0.60, 0.30), (0.5, 0.4, 0.3)
RIG = LampRig(
    np.array([[0.15, 0.03, 0.0], [-0.15, 0.03, 0.0]]),
    np.array([[0.2, 0.0, 1.0], [-0.2, 0.0, 1.0]]) / math.hypot(0.2, 1.0),
    1.2,
    40.0,
    (1.0, 0.97, 0.9),
)
SCATTER = 0.5


def _render(tilt_deg: float):
    """Flat floor z = 0 seen from 1 m up, the optical axis tilted ``tilt_deg`` from straight down:
    (observed, true radiance [H, W, 3], line-of-sight distance [H, W], rays [H, W, 3])."""
    from scipy.spatial.transform import Rotation

    k = _native.Raycaster(
        height=np.zeros((100, 100, 3), np.float32),
        albedo0=np.full((400, 400, 3), ALB, np.float32),
        albedo2=np.full((100, 100, 3), ALB, np.float32),
        size_m=(10.0, 10.0),
        texel_m=0.025,
        newton_steps=2,
        wall=None,
        wall_texel_m=0.01,
        walls_height_m=0.0,
        surface_z_m=30.0,
        beta_per_m=BETA,
        veil_rgb=VEIL,
        ambient_rgb=AMB,
        tex_freq=np.ones((4, 24, 3), np.float32),
        tex_phase=np.zeros((4, 24), np.float32),
    )
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    rays = np.stack([(u - W / 2) / F, (v - H / 2) / F, np.ones_like(u)], -1)
    water = WaterConfig(BETA, VEIL, 30.0, AMB, 0.0, SCATTER)
    lamps = [Lamp(p, a) for p, a in zip(RIG.p_c, RIG.axis_c)]
    table = backscatter_table(rays, lamps, water, LightsConfig(RIG.intensity, RIG.cone_half_angle_deg, RIG.colour_rgb))
    rt = rays.reshape(-1, 3).astype(np.float32)
    k.add_camera(
        rays_c=rt,
        ray_len=np.linalg.norm(rt, axis=1).astype(np.float32),
        width=W,
        height=H,
        fx=F,
        lamps=np.float32([[*p, *a] for p, a in zip(RIG.p_c, RIG.axis_c)]),
        lamp_rgb=RIG.colour_rgb,
        intensity=RIG.intensity,
        cone_half_angle_rad=math.radians(RIG.cone_half_angle_deg),
        bs_table=np.ascontiguousarray(table[0].permute(2, 3, 1, 0).numpy()),
        d_min_m=D_MIN_M,
        d_max_m=D_MAX_M,
    )
    R = (Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix() @ np.diag([1.0, -1.0, -1.0])).astype(np.float32)
    o = np.float32([5.0, 5.0, 1.0])
    args = dict(camera=0, R_w_c=R, o_w=o, lamps_on=1.0, animals_f=np.zeros((0, 21), np.float32), animals_i=np.zeros((0, 7), np.int32))
    seen = k.render(**args, ambient_on=1.0, true_radiance=False)
    true = k.render(**args, ambient_on=1.0, true_radiance=True)
    lit = k.render(**args, ambient_on=0.0, true_radiance=True)  # the lamps' light alone
    z = seen[1].astype(np.float64)
    dist = z * np.linalg.norm(rays, axis=-1)
    hwc = lambda r: r.transpose(1, 2, 0).astype(np.float64)
    return hwc(seen[0]), hwc(true[0]), hwc(lit[0]), dist, rays, R.astype(np.float64)


@pytest.mark.parametrize("tilt", [0.0, 30.0])
def test_lamp_irradiance_is_the_kernels(tilt):
    _, _, lit, dist, rays, R_w_c = _render(tilt)
    p_c = (rays * (dist / np.linalg.norm(rays, axis=-1))[..., None]).reshape(-1, 3)
    n_c = np.tile(R_w_c.T @ [0.0, 0.0, 1.0], (len(p_c), 1))  # the floor's normal, camera frame
    e = lamp_irradiance(RIG, p_c, n_c, BETA).reshape(H, W, 3)
    np.testing.assert_allclose(lit, np.asarray(ALB) * e, rtol=2e-3, atol=1e-6)


@pytest.mark.parametrize("tilt", [0.0, 30.0])
def test_lamp_aware_m8_recovers_the_true_radiance(tilt):
    seen, true, _, dist, rays, _ = _render(tilt)
    fits = [ChannelFit("m7", {"J": 0.0, "beta_per_m": b, "B": B, "lamp_scatter": SCATTER}, {}, 0.0, 1) for b, B in zip(BETA, VEIL)]
    back = lamp_backscatter(RIG, rays, dist, BETA, SCATTER)
    assert (back > 0).all() and back.mean() > 0.002  # not negligible: the test would see it missing
    got = correct(seen, dist, rays, fits, RIG)
    # the kernel interpolates the backscatter from an 8-pixel grid, this model per pixel
    np.testing.assert_allclose(got, true, rtol=0.01, atol=4e-3)
    assert np.median(np.abs(got - true)) < 5e-4
    plain = correct(seen, dist, rays, [ChannelFit("m7", {"J": 0.0, "beta_per_m": b, "B": B}, {}, 0.0, 1) for b, B in zip(BETA, VEIL)], RIG)
    assert np.abs(plain - true).max() > 5 * np.abs(got - true).max()  # M8 alone leaves the lamps' veil in
