"""The simulator's C++ kernels (hybrid_vio.sim._native) against small independent references:
closed-form ray casts (flat floor, a sphere), the M7 image formation of one pixel written out
by hand in numpy, the 8-bit exposure and the motion blur of a step edge."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hybrid_vio.sim.kernels import native as _native

W, H, F = 64, 48, 200.0
CX, CY = (W - 1) / 2, (H - 1) / 2
SIZE = (10.0, 10.0)
ALB0, ALB2 = (0.5, 0.4, 0.3), (0.2, 0.25, 0.1)
BETA, VEIL, AMB = (0.8, 0.17, 0.3), (0.03, 0.40, 0.20), (0.075, 0.60, 0.30)
LAMP_P, LAMP_AXIS, LAMP_RGB = np.array([0.1, 0.02, 0.0]), np.array([0.0, 0.0, 1.0]), (1.0, 0.9, 0.8)
INTENSITY, HALF_ANGLE = 1.2, math.radians(40.0)
N_D, D_MIN, D_MAX = 24, 0.05, 20.0


def _rays() -> np.ndarray:
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    return np.stack([(u - CX) / F, (v - CY) / F, np.ones_like(u)], -1).reshape(-1, 3).astype(np.float32)


def _kernel(lamps: bool):
    flat = np.zeros((100, 100, 3), np.float32)  # h = 0, gradient 0
    a0 = np.broadcast_to(np.float32(ALB0), (400, 400, 3)).copy()
    a2 = np.broadcast_to(np.float32(ALB2), (100, 100, 3)).copy()
    k = _native.Raycaster(
        height=flat,
        albedo0=a0,
        albedo2=a2,
        size_m=SIZE,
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
    rays = _rays()
    # backscatter table: the value of node z is z (channel c: (c + 1) z), the same in every cell,
    # so a lookup returns its fractional node index: a check of the log-distance mapping
    table = np.broadcast_to((np.arange(N_D, dtype=np.float32)[:, None] * np.float32([1, 2, 3]))[None, None], (6, 8, N_D, 3)).copy()
    lamp = np.float32([[*LAMP_P, *LAMP_AXIS]])
    k.add_camera(
        rays_c=rays,
        ray_len=np.linalg.norm(rays, axis=1).astype(np.float32),
        width=W,
        height=H,
        fx=F,
        lamps=lamp,
        lamp_rgb=LAMP_RGB,
        intensity=INTENSITY if lamps else 0.0,
        cone_half_angle_rad=HALF_ANGLE,
        bs_table=table,
        d_min_m=D_MIN,
        d_max_m=D_MAX,
    )
    return k, rays


def _pose(tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
    R_down = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # optical axis straight down
    R = Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix() @ R_down
    return R.astype(np.float32), np.float32([5.0, 5.0, 1.0])


NO_ANIMALS = (np.zeros((0, 21), np.float32), np.zeros((0, 7), np.int32))


def test_flat_floor_depth_is_the_closed_form_intersection():
    k, rays = _kernel(lamps=False)
    R, o = _pose(30.0)
    rad, depth, inst = k.render(camera=0, R_w_c=R, o_w=o, ambient_on=1.0, lamps_on=1.0, animals_f=NO_ANIMALS[0], animals_i=NO_ANIMALS[1])
    d_w = rays.astype(np.float64) @ R.T.astype(np.float64)
    down = d_w[:, 2] < -1e-4
    expected = np.where(down, -float(o[2]) / np.where(down, d_w[:, 2], -1.0), np.inf).reshape(H, W)
    assert np.all(inst == -1) and np.isfinite(expected).all()
    np.testing.assert_allclose(depth, expected, rtol=2e-6)
    # looking up, nothing but the surface at 30 m (no walls): depth is where the plane is met
    R_up = np.eye(3, dtype=np.float32)
    _, depth_up, _ = k.render(camera=0, R_w_c=R_up, o_w=o, ambient_on=1.0, lamps_on=1.0, animals_f=NO_ANIMALS[0], animals_i=NO_ANIMALS[1])
    np.testing.assert_allclose(depth_up, 29.0, rtol=1e-6)


def _m7_by_hand(r: np.ndarray, R: np.ndarray, o: np.ndarray, lamps: bool, ambient_on: float, lamps_on: float, clear_water: bool = False):
    """Depth and radiance of the flat floor along ray r, term by term (method.md M7);
    ``clear_water``: the true radiance J (the light on the floor as in the water, no line of
    sight attenuation, veil or backscatter)."""
    d = R @ r
    t = -float(o[2]) / d[2]
    dist = t * np.linalg.norm(r)
    n_w = np.array([0.0, 0.0, 1.0])
    # floor albedo: mip 0 and 2 blended by the footprint (texels per pixel), 2 levels per log2 unit
    cos_inc = max(abs(d @ n_w) / np.linalg.norm(r), 0.2)
    w = np.clip(np.log2(max(dist / F / cos_inc / 0.025, 1.0)) / 2, 0, 1)
    alb = np.array(ALB0) * (1 - w) + np.array(ALB2) * w
    E = ambient_on * np.array(AMB) * max(0.5 + 0.5 * n_w[2], 0.05)
    S = np.zeros(3)
    if lamps and lamps_on > 0:
        L = t * r - LAMP_P
        r_l = np.linalg.norm(L)
        Ld = L / r_l
        spot = math.exp(-((math.acos(np.clip(Ld @ LAMP_AXIS, -1, 1)) / HALF_ANGLE) ** 2))
        lam = max(-(Ld @ (R.T @ n_w)), 0.0)
        E = E + lamps_on * INTENSITY * spot * lam / r_l**2 * np.array(LAMP_RGB) * np.exp(-np.array(BETA) * r_l)
        iz = np.clip(math.log(np.clip(dist, D_MIN, D_MAX) / D_MIN) / math.log(D_MAX / D_MIN) * N_D - 0.5, 0, N_D - 1)
        S = lamps_on * iz * np.array([1.0, 2.0, 3.0])
    if clear_water:
        return t, alb * E
    T = np.exp(-np.array(BETA) * dist)
    # the veil is ambient light scattered: it dims with the ambient light
    return t, alb * E * T + ambient_on * np.array(VEIL) * (1 - T) + S


@pytest.mark.parametrize("lamps", [False, True])
@pytest.mark.parametrize("ambient_on, lamps_on", [(1.0, 1.0), (0.25, 0.0), (0.5, 0.5)])
def test_one_pixel_of_m7_by_hand(lamps, ambient_on, lamps_on):
    k, rays = _kernel(lamps)
    R, o = _pose(25.0)
    rad, depth, _ = k.render(
        camera=0, R_w_c=R, o_w=o, ambient_on=ambient_on, lamps_on=lamps_on, animals_f=NO_ANIMALS[0], animals_i=NO_ANIMALS[1]
    )
    for row, col in [(5, 7), (24, 31), (40, 60)]:
        t, I = _m7_by_hand(rays[row * W + col].astype(np.float64), R.astype(np.float64), o, lamps, ambient_on, lamps_on)
        assert depth[row, col] == pytest.approx(t, rel=2e-6)
        np.testing.assert_allclose(rad[:, row, col], I, rtol=2e-5, atol=1e-7)
    clear, depth_c, _ = k.render(
        camera=0,
        R_w_c=R,
        o_w=o,
        ambient_on=ambient_on,
        lamps_on=lamps_on,
        animals_f=NO_ANIMALS[0],
        animals_i=NO_ANIMALS[1],
        true_radiance=True,
    )
    np.testing.assert_array_equal(depth_c, depth)
    for row, col in [(5, 7), (40, 60)]:
        _, J = _m7_by_hand(rays[row * W + col].astype(np.float64), R.astype(np.float64), o, lamps, ambient_on, lamps_on, clear_water=True)
        np.testing.assert_allclose(clear[:, row, col], J, rtol=2e-5, atol=1e-7)
    if lamps and lamps_on > 0:  # the lamps light the floor: brighter than without them
        dark, _, _ = k.render(
            camera=0, R_w_c=R, o_w=o, ambient_on=ambient_on, lamps_on=0.0, animals_f=NO_ANIMALS[0], animals_i=NO_ANIMALS[1]
        )
        assert (rad[1] > dark[1] + 1e-3).mean() > 0.9


def test_a_sphere_on_the_floor_is_hit_where_its_closed_form_says():
    k, rays = _kernel(lamps=False)
    R, o = _pose(0.0)
    c, rad_m = np.array([5.03, 4.98, 0.04]), 0.05
    row = np.float32([*np.eye(3).reshape(-1), *c, rad_m, rad_m, rad_m, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3])
    # class 2 (scallop: no fringe, no arm cut-out), id 7, the whole image as its rectangle
    _, depth, inst = k.render(
        camera=0, R_w_c=R, o_w=o, ambient_on=1.0, lamps_on=1.0, animals_f=row[None], animals_i=np.int32([[2, 7, 0, H, 0, W, -1]])
    )
    d_w = rays.astype(np.float64) @ R.T.astype(np.float64)
    oc = o.astype(np.float64) - c
    A = (d_w * d_w).sum(1)
    B = 2 * d_w @ oc
    C = oc @ oc - rad_m**2
    disc = B * B - 4 * A * C
    hit = disc > 0
    t_sphere = np.where(hit, (-B - np.sqrt(np.maximum(disc, 0))) / (2 * A), np.inf)
    sure = np.abs(disc) > 1e-3 * np.abs(B * B).max()  # away from the grazing silhouette
    assert hit.sum() > 50
    np.testing.assert_array_equal((inst.reshape(-1) == 7)[sure], hit[sure])
    np.testing.assert_allclose(depth.reshape(-1)[hit & sure], t_sphere[hit & sure], rtol=1e-5)
    # the rest is floor, 1 m below the camera along the optical axis
    np.testing.assert_allclose(depth.reshape(-1)[~hit & sure], 1.0, rtol=1e-6)


def test_exposure_is_gamma_and_8_bit_rounding_in_bgr():
    rad = np.stack([np.linspace(0, 1.2, W * H), np.linspace(0, 0.5, W * H) ** 2, np.full(W * H, 0.3)]).reshape(3, H, W).astype(np.float32)
    vig = np.full((H, W), 0.9, np.float32)
    zero = np.zeros((3, H, W), np.float32)
    out = _native.expose(radiance=rad, vignette=vig, noise=zero, gain=0.85, shot_noise=0.0015, read_noise=0.0, gamma=2.2, colour=True)
    x = np.clip(rad.astype(np.float64) * 0.9 * 0.85, 0, 1)
    expected = np.floor(x ** (1 / 2.2) * 255 + 0.5).astype(np.uint8).transpose(1, 2, 0)[..., ::-1]
    assert out.shape == (H, W, 3) and out.dtype == np.uint8
    assert np.abs(out.astype(int) - expected).max() <= 1 and np.mean(out == expected) > 0.999
    # noise: shot + read variance, one draw each
    nz = np.ones((1, H, W), np.float32)
    grey = _native.expose(radiance=rad, vignette=vig, noise=nz, gain=1.0, shot_noise=0.01, read_noise=0.02, gamma=1.0, colour=False)
    y = np.clip(0.30 * rad[0] + 0.59 * rad[1] + 0.11 * rad[2], 0, None).astype(np.float64) * 0.9
    y = np.clip(y + np.sqrt(0.01 * y + 0.02**2), 0, 1)
    assert np.abs(grey.astype(int) - np.floor(y * 255 + 0.5)).max() <= 1


def test_motion_blur_of_a_step_edge_under_a_sideways_move():
    rays = _rays()
    img = np.zeros((3, H, W), np.float32)
    img[:, :, 32:] = 1.0
    depth = np.full((H, W), 2.0, np.float32)  # a fronto-parallel wall 2 m ahead
    cam = dict(width=W, height=H, fx=F, fy=F, cx=CX, cy=CY, model="none", distortion=[])
    # the camera at the end of the exposure sees the wall 2 px to the left: flow = -F t / z
    t_end = np.float32([0.02, 0.0, 0.0])  # X_end = X_mid + t: + 2 px at the end, - 2 px at the start
    out = _native.motion_blur(img=img, depth=depth, rays_c=rays, R_end_mid=np.eye(3, dtype=np.float32), t_end_mid=t_end, taps=3, **cam)
    assert out is not None
    # pixel u averages the image at u - 2, u, u + 2 (flow +2 px at the end of the exposure)
    row = out[0, 10]
    assert row[28] == pytest.approx(0.0) and row[36] == pytest.approx(1.0)
    assert row[31] == pytest.approx(1 / 3, abs=1e-6) and row[33] == pytest.approx(2 / 3, abs=1e-6)
    still = _native.motion_blur(
        img=img, depth=depth, rays_c=rays, R_end_mid=np.eye(3, dtype=np.float32), t_end_mid=np.float32([0.001, 0, 0]), taps=3, **cam
    )
    assert still is None  # 0.1 px: no visible blur


def test_bad_arrays_are_refused_with_their_name_and_shape():
    k, rays = _kernel(lamps=False)
    R, o = _pose(0.0)
    with pytest.raises(ValueError, match=r"R_w_c: expected a C-contiguous float32 array, got float64 \(3, 3\)"):
        k.render(
            camera=0, R_w_c=R.astype(np.float64), o_w=o, ambient_on=1.0, lamps_on=1.0, animals_f=NO_ANIMALS[0], animals_i=NO_ANIMALS[1]
        )
    with pytest.raises(ValueError, match=r"animals_i: expected shape \(0, 7\), got \(1, 6\)"):
        k.render(camera=0, R_w_c=R, o_w=o, ambient_on=1.0, lamps_on=1.0, animals_f=NO_ANIMALS[0], animals_i=np.zeros((1, 6), np.int32))
    with pytest.raises(ValueError, match="camera distortion model 'fisheye'"):
        _native.motion_blur(
            img=np.zeros((3, H, W), np.float32),
            depth=np.ones((H, W), np.float32),
            rays_c=rays,
            R_end_mid=np.eye(3, dtype=np.float32),
            t_end_mid=(0, 0, 0),
            taps=3,
            width=W,
            height=H,
            fx=F,
            fy=F,
            cx=CX,
            cy=CY,
            model="fisheye",
            distortion=[],
        )


def _look_at(o: np.ndarray, target: np.ndarray) -> np.ndarray:
    """R_w_c with the optical axis (z) from o towards target, image x roughly along world x."""
    z = (target - o) / np.linalg.norm(target - o)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], 1).astype(np.float32)


def test_appearance_map_is_worn_the_same_from_two_viewpoints():
    """A textured animal (flat relief inside a disk silhouette, albedo linear in u and v): in
    clear water and ambient light its flat top shows albedo x ambient exactly, and every hit
    point, found from depth, lies on the map where that albedo is, seen straight down or from
    the side: one 3-D object. Off the silhouette the floor is seen."""
    n = 32
    uv = (np.arange(n) + 0.5) / n * 2 - 1
    U, V = np.meshgrid(uv, uv)  # columns along u (x), rows along v (y)
    disk = U**2 + V**2 < 0.8**2
    amap = np.zeros((1, n, n, 6), np.float32)
    amap[0, ..., 0], amap[0, ..., 1], amap[0, ..., 2] = 0.2 + 0.3 * (U + 1), 0.2 + 0.3 * (V + 1), 0.5
    amap[0, ..., 3] = np.where(disk, 0.5, 0.0)
    k, rays = _kernel(lamps=False)
    k.set_appearances(amap)
    c, semi = np.array([5.0, 5.0, 0.05]), np.array([0.10, 0.06, 0.04])
    R_a = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    row = np.float32([*R_a.reshape(-1), *c, *semi, 0, 0, 0, 0, 0, 0])
    z_top = -0.5 + 1.5 * 0.5  # unit frame: kReliefBase + (1 - kReliefBase) h
    for o in (np.array([5.0, 5.0, 0.9]), np.array([5.35, 4.9, 0.75])):
        R = _look_at(o, c)
        rad, depth, inst = k.render(
            camera=0,
            R_w_c=R,
            o_w=o.astype(np.float32),
            ambient_on=1.0,
            lamps_on=0.0,
            animals_f=row[None],
            animals_i=np.int32([[2, 3, 0, H, 0, W, 0]]),
            true_radiance=True,
        )
        hit = inst.reshape(-1) == 3
        assert hit.sum() > 200
        X = o + depth.reshape(-1, 1)[hit] * (rays[hit].astype(np.float64) @ R.T.astype(np.float64))
        q = ((X - c) @ R_a) / semi  # the hit points in the animal's unit frame
        # on the silhouette (its bilinear edge reaches a texel, 2 / n, beyond the disk), never off it
        assert np.all(q[:, 0] ** 2 + q[:, 1] ** 2 < (0.8 + 2 / n) ** 2)
        top = np.abs(q[:, 2] - z_top) < 0.02
        assert top.mean() > 0.8
        want = np.stack([0.2 + 0.3 * (q[top, 0] + 1), 0.2 + 0.3 * (q[top, 1] + 1), np.full(top.sum(), 0.5)], 1)
        got = rad.reshape(3, -1)[:, hit][:, top].T / np.array(AMB)
        inner = q[top, 0] ** 2 + q[top, 1] ** 2 < 0.7**2  # away from the bilinear edge of the disk
        np.testing.assert_allclose(got[inner], want[inner], atol=0.01)
        # just outside the disk (inside the animal's box) the floor is seen
        outside = ~hit & (inst.reshape(-1) == -1)
        assert outside.sum() > 0
    with pytest.raises(ValueError, match="appearance index 1 outside the 1 set by set_appearances"):
        k.render(
            camera=0,
            R_w_c=R,
            o_w=o.astype(np.float32),
            ambient_on=1.0,
            lamps_on=0.0,
            animals_f=row[None],
            animals_i=np.int32([[2, 3, 0, H, 0, W, 1]]),
        )
