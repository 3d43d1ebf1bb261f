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


def motion_blur(img: torch.Tensor, depth: torch.Tensor, cam: CameraModel, rays_c: torch.Tensor,
                T_w_c_mid: np.ndarray, T_w_c_start: np.ndarray, T_w_c_end: np.ndarray, taps: int) -> torch.Tensor:
    """Averages ``img`` [3, H, W] (rendered at the mid-exposure pose) along each pixel's motion.

    Each pixel's point (rendered depth) is projected at the start and end of the exposure; the
    path between is sampled at ``taps`` points (linear in time: exposure << motion time scale).
    """
    H, W = cam.height, cam.width
    d = depth.reshape(-1)
    dd = torch.where(torch.isfinite(d), d, torch.full_like(d, 20.0))  # open water: far
    Xc = rays_c * dd[:, None]
    ends = []
    for T in (T_w_c_start, T_w_c_end):
        T_c_mid = np.linalg.inv(T) @ T_w_c_mid  # mid camera -> camera at the exposure end
        R = torch.as_tensor(T_c_mid[:3, :3], dtype=torch.float32)
        ends.append(project_torch(cam, Xc @ R.T + torch.as_tensor(T_c_mid[:3, 3], dtype=torch.float32)))
    u0 = project_torch(cam, Xc)
    f0, f1 = ends[0] - u0, ends[1] - u0
    if float(torch.maximum(f0.abs().max(), f1.abs().max())) < 0.35:
        return img  # sub-pixel motion: no visible blur
    acc = torch.zeros_like(img)
    base = torch.stack(torch.meshgrid(torch.arange(W, dtype=torch.float32), torch.arange(H, dtype=torch.float32),
                                      indexing="xy"), -1).reshape(-1, 2)
    scale = torch.tensor([2.0 / W, 2.0 / H])
    for a in np.linspace(0.0, 1.0, taps):
        flow = f0 * (1 - a) + f1 * a
        # the pixel u at time tau sees what the mid image shows at u - flow(u)
        g = ((base - flow + 0.5) * scale - 1.0).view(1, H, W, 2)
        acc += F.grid_sample(img[None], g, mode="bilinear", padding_mode="border", align_corners=False)[0]
    return acc / taps


def expose(radiance: torch.Tensor, vig: torch.Tensor, cfg: RenderConfig, gen: torch.Generator,
           colour: bool, exposure_scale: float = 1.0) -> np.ndarray:
    """Linear radiance [3, H, W] -> uint8 BGR [H, W, 3] (or grey [H, W]) with sensor noise."""
    x = radiance * vig[None] * cfg.gain * exposure_scale
    if not colour:  # mono sensor: luminance-weighted
        x = (0.30 * x[0] + 0.59 * x[1] + 0.11 * x[2])[None]
    x = x.clamp(min=0)
    noise = torch.randn(x.shape, generator=gen)
    noise2 = torch.randn(x.shape, generator=gen)
    x = x + torch.sqrt(cfg.shot_noise * x) * noise + cfg.read_noise * noise2
    x = x.clamp(0, 1) ** (1.0 / cfg.gamma)
    q = torch.floor(x * 255.0 + 0.5).to(torch.uint8).numpy()
    if not colour:
        return np.ascontiguousarray(q[0])
    return np.ascontiguousarray(q[::-1].transpose(1, 2, 0))  # RGB -> BGR for OpenCV
