"""Camera geometry for rendering: per-pixel rays (undistorted) and point projection with the
rig's distortion (pinhole radtan or equidistant), matching the CameraModel written to
sensor.yaml, so whoever reads the sequence projects exactly as the renderer did.
"""

from __future__ import annotations

import numpy as np
import torch

from hybrid_vio.data.rig import CameraModel


def pixel_rays(cam: CameraModel) -> np.ndarray:
    """[H, W, 3] ray directions in the optical frame with z = 1 (so t along a ray = depth).

    The inverse of :func:`project` by iteration (radtan: fixed point, equidistant: Newton on
    theta), so rays and projection agree to ~1e-9 px.
    """
    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    xd, yd = (u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy
    d = cam.distortion
    if cam.distortion_model == "radtan":
        k1, k2, p1, p2 = d
        x, y = xd.copy(), yd.copy()
        for _ in range(60):
            r2 = x * x + y * y
            radial = 1 + k1 * r2 + k2 * r2 * r2
            x = (xd - (2 * p1 * x * y + p2 * (r2 + 2 * x * x))) / radial
            y = (yd - (p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)) / radial
    elif cam.distortion_model == "equidistant":
        k1, k2, k3, k4 = d
        thd = np.sqrt(xd * xd + yd * yd)
        th = thd.copy()
        for _ in range(30):
            f = th * (1 + k1 * th**2 + k2 * th**4 + k3 * th**6 + k4 * th**8) - thd
            fp = 1 + 3 * k1 * th**2 + 5 * k2 * th**4 + 7 * k3 * th**6 + 9 * k4 * th**8
            th = np.clip(th - f / fp, 0.0, 1.55)
        s = np.where(thd > 1e-12, np.tan(th) / np.maximum(thd, 1e-12), 1.0)
        x, y = xd * s, yd * s
    else:
        x, y = xd, yd
    return np.stack([x, y, np.ones_like(x)], axis=-1)


def _distort(cam: CameraModel, x, y, xp):
    """Normalised undistorted (x, y) -> distorted, for numpy arrays (xp=np) or torch tensors
    (xp=torch): one formula for both, the models of the C++ runtime's CameraModel."""
    d = cam.distortion
    if cam.distortion_model == "radtan":
        k1, k2, p1, p2 = d
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 * r2
        return (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)
    if cam.distortion_model == "equidistant":
        k1, k2, k3, k4 = d
        r = xp.sqrt(x * x + y * y)
        th = xp.arctan(r)
        th2 = th * th
        thd = th * (1 + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4))))
        s = xp.where(r > 1e-12, thd / r.clip(min=1e-12), xp.ones_like(r))
        return x * s, y * s
    return x, y


def project(cam: CameraModel, p_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels [N, 2] of optical-frame points [N, 3] and a mask of points in front (z > 1 cm)."""
    p = np.asarray(p_c, dtype=np.float64).reshape(-1, 3)
    z = p[:, 2]
    front = z > 0.01
    zs = np.where(front, z, 1.0)
    x, y = p[:, 0] / zs, p[:, 1] / zs
    xd, yd = _distort(cam, x, y, np)
    return np.stack([cam.fx * xd + cam.cx, cam.fy * yd + cam.cy], axis=1), front


def project_torch(cam: CameraModel, p_c: torch.Tensor) -> torch.Tensor:
    """Float32 torch version of :func:`project` for dense per-pixel work (no front mask)."""
    z = p_c[:, 2].clamp(min=0.01)
    x, y = p_c[:, 0] / z, p_c[:, 1] / z
    xd, yd = _distort(cam, x, y, torch)
    return torch.stack([cam.fx * xd + cam.cx, cam.fy * yd + cam.cy], dim=1)
