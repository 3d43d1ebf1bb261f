"""The pinhole camera both rasterisers take: world -> camera ``p_c = R_cw p_w + t_cw``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class PinholeCamera:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    R_cw: np.ndarray  # [3, 3]
    t_cw: np.ndarray  # [3]

    @staticmethod
    def from_pose(T_w_c: np.ndarray, width: int, height: int, fx: float, fy: float, cx: float, cy: float):
        T_c_w = np.linalg.inv(T_w_c)
        return PinholeCamera(width, height, fx, fy, cx, cy, T_c_w[:3, :3].copy(), T_c_w[:3, 3].copy())

    def crop(self, x0: int, y0: int, width: int, height: int) -> PinholeCamera:
        """The same camera seeing only the pixel window [x0, x0 + width) x [y0, y0 + height)."""
        return PinholeCamera(width, height, self.fx, self.fy, self.cx - x0, self.cy - y0, self.R_cw, self.t_cw)
