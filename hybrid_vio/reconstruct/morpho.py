"""Non-contact morphometrics of a specimen from its Gaussians' centres.

1. The floor: a plane fitted to the points in the box with the points above it trimmed away
   (the animal) over a few rounds (robust to the animal covering up to about half the box).
2. The animal: points more than ``min_height_m`` above that plane.
3. Its shape: the upper half of an ellipsoid resting on the floor, ``h(u, v) = z_c + c sqrt(1 -
   (u'/a)^2 - (v'/b)^2)`` in the plane's frame (u', v' = u, v about the centre, rotated by the
   yaw), fitted by least squares to the animal points (scipy). The equator (where the outline
   of the points is) lies above the floor, so a and b come from what the camera sees; c, the
   semi-height, from the cap's curvature, so the part buried in the sediment is included, as
   in the simulator's size_m (the full ellipsoid's extents).
length = 2 max(a, b) (the animal's x), width = 2 min(a, b), height = 2 c, volume = 4/3 pi a b c.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from hybrid_vio.errors import InputError


def floor_plane(points: np.ndarray, rounds: int = 6, keep_below_m: float = 0.003) -> tuple[np.ndarray, np.ndarray]:
    """(point on the plane, unit normal pointing up, +z world) by trimmed least squares."""
    sel = np.ones(len(points), bool)
    for _ in range(rounds):
        c = points[sel].mean(0)
        _, _, vt = np.linalg.svd(points[sel] - c, full_matrices=False)
        n = vt[2] if vt[2][2] > 0 else -vt[2]
        h = (points - c) @ n
        sel = h < keep_below_m
        if sel.sum() < 20:
            raise InputError("morphometrics: fewer than 20 points near the floor in the box")
    return c, n


def _model(x, uv):
    """Height above the floor: the cap of the ellipsoid inside its outline, the floor (0) outside."""
    u0, v0, yaw, la, lb, zc, lc = x
    cy, sy = np.cos(yaw), np.sin(yaw)
    du, dv = uv[:, 0] - u0, uv[:, 1] - v0
    q = ((cy * du + sy * dv) / np.exp(la)) ** 2 + ((-sy * du + cy * dv) / np.exp(lb)) ** 2
    return np.where(q < 1, zc + np.exp(lc) * np.sqrt(np.clip(1 - q, 0, None)), 0.0)


def measure(points_w: np.ndarray, min_height_m: float = 0.005) -> dict:
    """Morphometrics (metres, m^3) and how each was measured. The floor-plus-cap height model is
    fitted to every point of the box (robust loss), so floor points outside the outline hold
    the outline in and noise on the floor does not read as animal."""
    c, n = floor_plane(points_w)
    e1 = np.cross(n, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    rel = points_w - c
    h = rel @ n
    uv_all = np.stack([rel @ e1, rel @ e2], 1)
    animal = h > min_height_m
    if animal.sum() < 30:
        raise InputError(f"morphometrics: {int(animal.sum())} points above the floor, need >= 30")
    uv = uv_all[animal]
    w, vec = np.linalg.eigh(np.cov(uv.T))
    yaw0 = float(np.arctan2(vec[1, 1], vec[0, 1]))
    r0 = np.sqrt(np.maximum(w[::-1], 1e-8)) * 2.0
    zmax = float(np.percentile(h[animal], 98))
    x0 = [*uv.mean(0), yaw0, np.log(r0[0]), np.log(r0[1]), 0.3 * zmax, np.log(0.7 * zmax)]
    lo = [-np.inf, -np.inf, -np.inf, np.log(1e-3), np.log(1e-3), 0.0, np.log(1e-4)]
    hi = [np.inf, np.inf, np.inf, np.log(1.0), np.log(1.0), 0.5, np.log(0.5)]
    sol = least_squares(lambda x: _model(x, uv_all) - h, x0, bounds=(lo, hi), loss="soft_l1", f_scale=0.002)
    a, b, cc = np.exp(sol.x[3]), np.exp(sol.x[4]), np.exp(sol.x[6])
    return {
        "length_m": float(2 * max(a, b)),
        "width_m": float(2 * min(a, b)),
        "height_m": float(2 * cc),
        "volume_m3": float(4 / 3 * np.pi * a * b * cc),
        "method": {
            "points": f"{len(h)} Gaussian centres in the box, {int(animal.sum())} > "
            f"{min_height_m * 1000:.0f} mm above the floor (initial outline)",
            "floor": "plane by trimmed least squares over the box's points",
            "shape": "floor + upper half-ellipsoid h = z_c + c sqrt(1 - (u/a)^2 - (v/b)^2) inside the "
            "outline, 0 outside, fitted to all points (soft-L1)",
            "length_m": "2 max(a, b)",
            "width_m": "2 min(a, b)",
            "height_m": "2 c (full ellipsoid)",
            "volume_m3": "4/3 pi a b c",
        },
        "fit_rms_m": float(np.sqrt(np.mean(sol.fun**2))),
        "equator_above_floor_m": float(sol.x[5]),
    }
