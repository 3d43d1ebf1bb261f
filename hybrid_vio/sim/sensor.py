"""Optics and sensor: motion blur over the shutter time, vignetting, exposure, shot and read
noise, gamma and 8-bit quantisation (the per-pixel work in the C++ kernels of
``hybrid_vio.sim._native``, sim_cpp/src/sensor.cpp).

Motion blur is exact per pixel to first order: each pixel's 3-D point (from the rendered depth)
is re-projected with the camera poses over the exposure, and the sharp image is averaged
along that image-motion path (so blur follows rotation, translation and depth).
"""

from __future__ import annotations

import numpy as np
import torch

from hybrid_vio.data.rig import CameraModel
from hybrid_vio.sim.config import RenderConfig
from hybrid_vio.sim.kernels import native as _native


def vignette(cam: CameraModel, ray_len: np.ndarray, strength: float) -> np.ndarray:
    """[H, W] float32 cos^4 fall-off of the lens (ray_len: |ray| of z = 1 rays), mixed by
    ``strength`` (0 none)."""
    cos = 1.0 / np.asarray(ray_len, dtype=np.float32)
    return ((1 - strength) + strength * cos**4).astype(np.float32).reshape(cam.height, cam.width)


def _camera_args(cam: CameraModel) -> dict:
    return dict(
        width=cam.width,
        height=cam.height,
        fx=cam.fx,
        fy=cam.fy,
        cx=cam.cx,
        cy=cam.cy,
        model=cam.distortion_model,
        distortion=list(cam.distortion),
    )


def motion_blur(
    img: np.ndarray,
    depth: np.ndarray,
    cam: CameraModel,
    rays_c: np.ndarray,
    T_w_c_mid: np.ndarray,
    T_w_c_start: np.ndarray,
    T_w_c_end: np.ndarray,
    taps: int,
) -> np.ndarray:
    """Averages ``img`` [3, H, W] (rendered at the mid-exposure pose) along each pixel's motion.

    Each pixel's point (rendered depth) is projected at the end of the exposure; the path from
    the start (mirrored: start and end poses are symmetric about the mid-exposure pose, the
    motion over a shutter time is linear to first order) to the end is sampled at ``taps``
    points. Returns ``img`` itself where no pixel moves a third of a pixel.
    """
    del T_w_c_start
    T_c_mid = np.linalg.inv(T_w_c_end) @ T_w_c_mid  # mid camera -> camera at the exposure end
    out = _native.motion_blur(
        img=img,
        depth=depth,
        rays_c=rays_c,
        R_end_mid=np.ascontiguousarray(T_c_mid[:3, :3], dtype=np.float32),
        t_end_mid=T_c_mid[:3, 3].astype(np.float32),
        taps=taps,
        **_camera_args(cam),
    )
    return img if out is None else out


def expose(
    radiance: np.ndarray, vig: np.ndarray, cfg: RenderConfig, gen: torch.Generator, colour: bool, exposure_scale: float = 1.0
) -> np.ndarray:
    """Linear radiance [3, H, W] -> uint8 BGR [H, W, 3] (or grey [H, W]) with sensor noise.

    The noise draws come from ``gen`` (torch, seeded per frame and camera: same bytes for any
    number of worker processes)."""
    _, H, W = radiance.shape
    noise = torch.randn((3 if colour else 1, H, W), generator=gen).numpy()
    return _native.expose(
        radiance=radiance,
        vignette=vig,
        noise=noise,
        gain=cfg.gain * exposure_scale,
        shot_noise=cfg.shot_noise,
        read_noise=cfg.read_noise,
        gamma=cfg.gamma,
        colour=colour,
    )
