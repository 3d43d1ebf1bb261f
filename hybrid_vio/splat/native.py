"""The C++ rasteriser through the runtime extension (hybrid_vio._runtime.splat_*)."""

from __future__ import annotations

import numpy as np

from hybrid_vio.splat.camera import PinholeCamera

PARAM_KEYS = ("means", "log_scales", "quats", "opacity_logits", "colours")


def _rt():
    from hybrid_vio.runtime import native

    return native


def render(p: dict, cam: PinholeCamera, background=(0.0, 0.0, 0.0), threads: int = 0):
    """(image [H, W, 3] float64, state for :func:`backward`)."""
    return _rt().splat_render(
        **{k: p[k] for k in PARAM_KEYS},
        width=cam.width,
        height=cam.height,
        fxfycxcy=(cam.fx, cam.fy, cam.cx, cam.cy),
        R_cw=np.asarray(cam.R_cw, dtype=np.float64),
        t_cw=np.asarray(cam.t_cw, dtype=np.float64),
        background=tuple(background),
        threads=threads,
    )


def backward(state, dL_dimage: np.ndarray) -> dict:
    """dL/d(parameters) (keys of PARAM_KEYS) and dL/d(pixel mean) ('mean2d')."""
    return _rt().splat_backward(state, np.ascontiguousarray(dL_dimage, dtype=np.float64))
