"""Optics and sensor: motion blur over the shutter time, vignetting, exposure, shot and read
noise, gamma and 8-bit quantisation.

Motion blur is exact per pixel to first order: each pixel's 3-D point (from the rendered depth)
is re-projected with the camera poses over the exposure, and the sharp image is averaged
along that image-motion path (so blur follows rotation, translation and depth).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from hybrid_vio.data.rig import CameraModel
from hybrid_vio.sim.camera import project_torch
from hybrid_vio.sim.config import RenderConfig


def vignette(cam: CameraModel, rays_c: torch.Tensor, strength: float) -> torch.Tensor:
    """[H, W] cos^4 fall-off of the lens, mixed by ``strength`` (0 none)."""
    cos = 1.0 / rays_c.norm(dim=1)
    return ((1 - strength) + strength * cos ** 4).reshape(cam.height, cam.width)


_BASE: dict[tuple[int, int], torch.Tensor] = {}


def _base_grid(W: int, H: int) -> torch.Tensor:
    if (W, H) not in _BASE:
        uv = torch.stack(torch.meshgrid(torch.arange(W, dtype=torch.float32), torch.arange(H, dtype=torch.float32),
                                        indexing="xy"), -1).reshape(-1, 2)
        _BASE[(W, H)] = (uv + 0.5) * torch.tensor([2.0 / W, 2.0 / H]) - 1.0
    return _BASE[(W, H)]


def motion_blur(img: torch.Tensor, depth: torch.Tensor, cam: CameraModel, rays_c: torch.Tensor,
                T_w_c_mid: np.ndarray, T_w_c_start: np.ndarray, T_w_c_end: np.ndarray, taps: int) -> torch.Tensor:
    """Averages ``img`` [3, H, W] (rendered at the mid-exposure pose) along each pixel's motion.

    Each pixel's point (rendered depth) is projected at the start and end of the exposure; the
    path between is sampled at ``taps`` points (linear in time: exposure << motion time scale).
    """
    H, W = cam.height, cam.width
    # the motion over a shutter time is linear to first order: project at the end only and
    # mirror for the start (start and end poses are symmetric about the mid-exposure pose)
    del T_w_c_start
    T_c_mid = np.linalg.inv(T_w_c_end) @ T_w_c_mid  # mid camera -> camera at the exposure end
    R = torch.as_tensor(T_c_mid[:3, :3], dtype=torch.float32)
    tr = torch.as_tensor(T_c_mid[:3, 3], dtype=torch.float32)

    def flow(sel) -> torch.Tensor:
        d = depth.reshape(-1)[sel]
        Xc = rays_c[sel] * torch.where(torch.isfinite(d), d, torch.full_like(d, 20.0))[:, None]  # open water: far
        return project_torch(cam, Xc @ R.T + tr) - project_torch(cam, Xc)

    # the image motion is smooth except at depth edges: a sparse check (every 4th pixel, with a
    # margin) skips the dense work on the many frames that move less than a third of a pixel
    sparse = (torch.arange(0, H, 4)[:, None] * W + torch.arange(0, W, 4)[None, :]).reshape(-1)
    if float(flow(sparse).abs().max()) < 0.25:
        return img
    f1 = flow(slice(None))
    f0 = -f1
    if float(f1.abs().max()) < 0.35:
        return img  # sub-pixel motion: no visible blur
    acc = torch.zeros_like(img)
    base = _base_grid(W, H)  # normalised pixel centres
    scale = torch.tensor([2.0 / W, 2.0 / H])
    for a in np.linspace(0.0, 1.0, taps):
        # the pixel u at time tau sees what the mid image shows at u - flow(u)
        g = (base - (f0 * (1 - a) + f1 * a) * scale).view(1, H, W, 2)
        acc += F.grid_sample(img[None], g, mode="bilinear", padding_mode="border", align_corners=False)[0]
    return acc / taps


def expose(radiance: torch.Tensor, vig: torch.Tensor, cfg: RenderConfig, gen: torch.Generator,
           colour: bool, exposure_scale: float = 1.0) -> np.ndarray:
    """Linear radiance [3, H, W] -> uint8 BGR [H, W, 3] (or grey [H, W]) with sensor noise."""
    x = radiance * vig[None] * cfg.gain * exposure_scale
    if not colour:  # mono sensor: luminance-weighted
        x = (0.30 * x[0] + 0.59 * x[1] + 0.11 * x[2])[None]
    x = x.clamp(min=0)
    # shot (Poisson, variance ~ signal) and read noise are independent Gaussians: one draw of
    # their summed variance
    x = x + torch.sqrt(cfg.shot_noise * x + cfg.read_noise ** 2) * torch.randn(x.shape, generator=gen)
    x = x.clamp(0, 1) ** (1.0 / cfg.gamma)
    q = torch.floor(x * 255.0 + 0.5).to(torch.uint8).numpy()
    if not colour:
        return np.ascontiguousarray(q[0])
    return np.ascontiguousarray(q[::-1].transpose(1, 2, 0))  # RGB -> BGR for OpenCV
