"""Non-contact morphometrics of a specimen from its Gaussians.

1. Height map: the Gaussians in the box rendered straight down by the same rasteriser (a camera
   10 m above, ~orthographic) with "colour" = height, so each ground cell holds the
   alpha-weighted height of the surface a camera above would see, and its coverage.
2. Floor: the sediment is not flat at the centimetre scale (the tank's relief), so no single
   plane through the box holds it. A quadratic surface is fitted (soft-L1) to the ring around
   the animal only; the animal's footprint is found from the height above that floor (the
   connected part at the box's centre, dilated) and the floor refitted without it, a few
   rounds. Under the animal the floor is the ring's surface carried in.
3. The animal: cells more than ``outline_frac`` of its top height above the floor (the
   connected part at the centre, holes filled): its footprint. Its outline: an ellipse fitted
   to the footprint's edge cells that border seen floor (the floor behind the animal, hidden
   from the survey's oblique views, leaves no edge there). Length and width: the ellipse's
   axes; visible height: the top (98th percentile) above the floor; visible volume: the height
   above the floor summed over the footprint.
4. The shape model of the simulator's ``size_m`` (a full ellipsoid partly buried): with that
   ellipse fixed, the height above the floor well inside it (q < INNER_Q) is
   ``z_c + c sqrt(1 - q)`` (linear in z_c, c: least squares); height = 2 c (buried part
   included), volume = 4/3 pi a b c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_vio.errors import InputError

CAMERA_HEIGHT_M = 10.0
INNER_Q = 0.7  # (r / outline)^2 inside which the cap is fitted


@dataclass
class HeightMap:
    z_m: np.ndarray  # [H, W] surface height (world z), NaN where uncovered
    cover: np.ndarray  # [H, W] accumulated opacity
    uv_m: np.ndarray  # [H, W, 2] cell centres in the horizontal frame (e1, e2) about the centre
    res_m: float


def _frame(box) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    up = np.array([0.0, 0.0, 1.0])
    x = box.R_w_box[:, 0] - box.R_w_box[2, 0] * up
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    e1 = x / np.linalg.norm(x)
    return e1, np.cross(up, e1), up


def height_map(p: dict, box, res_m: float = 0.0015, threads: int = 0) -> HeightMap:
    """The Gaussians with centres in ``box`` seen from straight above (see the module doc)."""
    from hybrid_vio.splat import native
    from hybrid_vio.splat.camera import PinholeCamera

    inside = box.contains(p["means"])
    if inside.sum() < 30:
        raise InputError(f"morphometrics: {int(inside.sum())} Gaussians in the box, need >= 30")
    q = {k: p[k][inside] for k in native.PARAM_KEYS}
    e1, e2, up = _frame(box)
    half = np.abs(box.half_m @ np.abs(box.R_w_box.T @ np.c_[e1, e2]))  # horizontal half-extents
    W, H = (np.ceil(2 * half / res_m).astype(int) // 2 * 2 + 2).tolist()
    z0 = float(box.centre_w[2] - box.half_m[2] - 0.05)
    # "colour" 0: height above z0 + 1 (positive), 1: one; their ratio is the mean height
    q["colours"] = np.c_[q["means"][:, 2] - z0 + 1.0, np.ones(len(q["means"])), np.zeros(len(q["means"]))]
    R_cw = np.stack([e1, -e2, -up])
    o_w = box.centre_w + CAMERA_HEIGHT_M * up
    f = CAMERA_HEIGHT_M / res_m
    cam = PinholeCamera(W, H, f, f, W / 2, H / 2, R_cw, -R_cw @ o_w)
    img, _ = native.render(q, cam, (0.0, 0.0, 0.0), threads)
    cover = img[..., 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(cover > 0.5, img[..., 0] / cover - 1.0 + z0, np.nan)
    # heights are along the optical axis: a cell's (u, v) scales with 1 - dz / camera height (~0.3 %)
    u = (np.arange(W) + 0.5 - W / 2) * res_m
    v = -(np.arange(H) + 0.5 - H / 2) * res_m
    uu, vv = np.meshgrid(u, v)
    return HeightMap(z, cover, np.stack([uu, vv], -1), res_m)


def _quadratic(uv: np.ndarray) -> np.ndarray:
    u, v = uv[:, 0], uv[:, 1]
    return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], 1)


def _fit_floor(uv: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Quadratic coefficients, soft-L1 (2 mm): the floor's own relief and stray animal cells
    weigh less than a plain least-squares fit would let them."""
    from scipy.optimize import least_squares

    A = _quadratic(uv)
    c0 = np.linalg.lstsq(A, z, rcond=None)[0]
    return least_squares(lambda c: A @ c - z, c0, loss="soft_l1", f_scale=0.002).x


def _central_component(mask: np.ndarray) -> np.ndarray:
    """The connected part of ``mask`` nearest the map's centre, holes filled."""
    import cv2
    from scipy import ndimage

    n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros_like(mask)
    H, W = mask.shape
    yy, xx = np.nonzero(mask)
    d = (yy - H / 2) ** 2 + (xx - W / 2) ** 2
    keep = lab == lab[yy[np.argmin(d)], xx[np.argmin(d)]]
    return ndimage.binary_fill_holes(keep)


def floor_and_footprint(hm: HeightMap, rounds: int = 4, seed_height_m: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """(floor height [H, W], the animal's footprint [H, W] bool) by the ring rounds above."""
    from scipy import ndimage

    valid = np.isfinite(hm.z_m)
    if valid.sum() < 50:
        raise InputError(f"morphometrics: {int(valid.sum())} covered cells in the height map, need >= 50")
    H, W = valid.shape
    uv = hm.uv_m.reshape(-1, 2)
    # start: the ring outside an ellipse of half the box (the animal is annotated at the centre)
    r = (hm.uv_m[..., 0] / (hm.uv_m[..., 0].max() * 0.6)) ** 2 + (hm.uv_m[..., 1] / (hm.uv_m[..., 1].max() * 0.6)) ** 2
    foot = r < 1
    for _ in range(rounds):
        ring = valid & ~ndimage.binary_dilation(foot, iterations=max(2, int(0.006 / hm.res_m)))
        if ring.sum() < 30:
            raise InputError(f"morphometrics: {int(ring.sum())} floor cells around the animal, need >= 30")
        c = _fit_floor(uv[ring.ravel()], hm.z_m[ring])
        floor = (_quadratic(uv) @ c).reshape(H, W)
        foot = _central_component(valid & (hm.z_m - floor > seed_height_m))
        if not foot.any():
            raise InputError(f"morphometrics: nothing more than {seed_height_m * 1000:.0f} mm above the floor near the centre")
    return floor, foot


def outline_ellipse(foot: np.ndarray, seen: np.ndarray, hm: HeightMap) -> tuple[np.ndarray, float, float, np.ndarray]:
    """(centre [2], semi-axes a >= b, axes [2, 2] as columns) of the footprint's outline: an
    ellipse fitted (cv2.fitEllipse) to the outline cells that border seen floor. Where the floor
    behind the animal was never seen (no cell covered) the outline is where the views stopped,
    not the animal's edge, so those cells do not vote. Too few left: the footprint's moments (a
    filled ellipse's semi-axes are twice its standard deviations)."""
    import cv2
    from scipy import ndimage

    edge = foot & ~ndimage.binary_erosion(foot)
    free = edge & ndimage.binary_erosion(seen, iterations=2, border_value=1)
    pts = hm.uv_m[free]
    if len(pts) >= 20:
        (cu, cv), (d1, d2), ang = cv2.fitEllipse(pts.astype(np.float32))
        th = np.radians(ang)
        e1, e2 = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        (a, ea), (b, eb) = sorted([(d1 / 2, e1), (d2 / 2, e2)], key=lambda x: -x[0])
        return np.array([cu, cv]), float(a), float(b), np.c_[ea, eb]
    uv = hm.uv_m[foot]
    centre = uv.mean(0)
    w, vec = np.linalg.eigh(np.cov((uv - centre).T))
    a, b = 2 * np.sqrt(np.maximum(w[::-1], 0.0))
    return centre, float(a), float(b), vec[:, ::-1]


def animal_footprint(hm: HeightMap, outline_frac: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(height above the floor [H, W], the footprint [H, W] bool, the top height) (steps 2-3)."""
    floor, seed = floor_and_footprint(hm)
    above = hm.z_m - floor
    top = float(np.nanpercentile(above[seed], 98))
    foot = _central_component(np.nan_to_num(above, nan=-1.0) > max(outline_frac * top, 0.001))
    foot &= np.isfinite(above)
    if foot.sum() < 30:
        raise InputError(f"morphometrics: the footprint has {int(foot.sum())} cells, need >= 30")
    return above, foot, top


def measure(p: dict, box, outline_frac: float = 0.12, res_m: float = 0.0015) -> dict:
    """Morphometrics (metres, m^3) of the Gaussians ``p`` in ``box`` and how each was measured."""
    hm = height_map(p, box, res_m)
    above, foot, top = animal_footprint(hm, outline_frac)
    uv = hm.uv_m[foot]
    centre, a, b, axes = outline_ellipse(foot, np.isfinite(above), hm)
    t = (uv - centre) @ axes
    q = (t[:, 0] / a) ** 2 + (t[:, 1] / b) ** 2
    h = above[foot]
    inner = q < INNER_Q  # the cap itself, away from the outline's blur and the wall below it
    A = np.c_[np.ones(inner.sum()), np.sqrt(1 - q[inner])]
    z_c, c = np.linalg.lstsq(A, h[inner], rcond=None)[0]
    if c <= 0:
        raise InputError(f"morphometrics: the footprint's heights do not rise inward (cap {c * 1000:.1f} mm)")
    length, width = 2 * a, 2 * b
    cell = res_m * res_m
    ring = np.isfinite(above) & ~foot
    return {
        "length_m": float(length),
        "width_m": float(width),
        "height_m": float(2 * c),
        "volume_m3": float(4 / 3 * np.pi * a * b * c),
        "visible_height_m": top,
        "visible_volume_m3": float(np.clip(h, 0, None).sum() * cell),
        "method": {
            "height_map": f"Gaussians in the box rendered from {CAMERA_HEIGHT_M:.0f} m straight above, "
            f"{res_m * 1000:.1f} mm cells, alpha-weighted height",
            "floor": "quadratic surface (soft-L1) fitted to the ring around the footprint, 4 rounds",
            "footprint": f"connected cells at the centre more than {outline_frac:.2f} x the top height above the floor",
            "length_m": "long axis of the ellipse fitted to the footprint's edge where it borders seen floor",
            "width_m": "its short axis",
            "height_m": f"2 c of the ellipsoid z_c + c sqrt(1 - q) fitted where q < {INNER_Q} in the footprint's ellipse "
            "(buried part included, as size_m)",
            "volume_m3": "4/3 pi a b c of that ellipsoid",
            "visible_height_m": "98th percentile of the height above the floor in the footprint",
            "visible_volume_m3": "height above the floor summed over the footprint",
        },
        "equator_above_floor_m": float(z_c),
        "floor_rms_m": float(np.sqrt(np.nanmean(above[ring] ** 2))) if ring.any() else None,
        "footprint_cells": int(foot.sum()),
    }
