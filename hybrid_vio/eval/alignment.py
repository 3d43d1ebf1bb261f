"""Aligning an estimate to the ground truth before the error is measured.

Modes (``ALIGN_MODES``):
- ``none``: the estimate as it is.
- ``se3``: rotation + translation minimising the position error (Umeyama 1991, no scale), as
  ``evo_ape --align``.
- ``sim3``: the same with a scale factor, as ``evo_ape --align --correct_scale``; for monocular
  methods whose scale is unobservable.
- ``posyaw``: translation + rotation about the gravity axis z only (4 DoF), the transformation
  that visual-inertial odometry cannot observe (gravity fixes roll and pitch); evo lacks it.

The transformation maps estimate poses into the ground-truth world:
``p' = s R p + t`` and ``R_w_b' = R R_w_b`` (a scale does not change orientations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_vio.errors import InputError

ALIGN_MODES = ("none", "se3", "sim3", "posyaw")
MIN_POSES = {"none": 1, "se3": 3, "sim3": 3, "posyaw": 2}


@dataclass(frozen=True)
class Alignment:
    mode: str
    R: np.ndarray  # [3, 3]
    t: np.ndarray  # [3] m
    s: float  # scale, 1 unless sim3

    def apply(self, p: np.ndarray, R_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.s * p @ self.R.T + self.t, self.R @ R_w

    def matrix(self) -> np.ndarray:
        """4x4 similarity [sR t; 0 1]."""
        T = np.eye(4)
        T[:3, :3] = self.s * self.R
        T[:3, 3] = self.t
        return T

    @property
    def yaw_rad(self) -> float:
        return float(np.arctan2(self.R[1, 0], self.R[0, 0]))


def umeyama(x: np.ndarray, y: np.ndarray, with_scale: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """(R, t, s) minimising sum ||y - (s R x + t)||^2 for point sets x, y of shape [N, 3]."""
    n = x.shape[0]
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    var_x = float((xc * xc).sum()) / n
    cov = yc.T @ xc / n
    U, d, Vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < 2:
        raise InputError(
            f"the {n} matched positions are (nearly) collinear or coincident: a rotation cannot be "
            "estimated from them; use --align none (or posyaw for motion along a line)"
        )
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0.0:  # a reflection: flip the weakest axis
        S[2, 2] = -1.0
    R = U @ S @ Vt
    s = float(np.trace(np.diag(d) @ S) / var_x) if with_scale else 1.0
    return R, my - s * R @ mx, s


def posyaw(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R_z(yaw), t) minimising sum ||y - (R x + t)||^2 over yaw and t (closed form)."""
    xc, yc = x - x.mean(axis=0), y - y.mean(axis=0)
    # d/dyaw of the cost vanishes at atan2(sum x_c × y_c |z, sum of the xy dot products).
    a = float((xc[:, 0] * yc[:, 0] + xc[:, 1] * yc[:, 1]).sum())
    b = float((xc[:, 0] * yc[:, 1] - xc[:, 1] * yc[:, 0]).sum())
    yaw = np.arctan2(b, a) if (a or b) else 0.0
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return R, y.mean(axis=0) - R @ x.mean(axis=0)


def align(p_est: np.ndarray, p_gt: np.ndarray, mode: str, n_first: int | None = None) -> Alignment:
    """The alignment of estimate positions to ground-truth positions (matched rows).

    ``n_first``: use only the first n matches (evo's --n_to_align); default all.
    """
    if mode not in ALIGN_MODES:
        raise InputError(f"unknown alignment '{mode}' (choose one of {', '.join(ALIGN_MODES)})")
    if n_first is not None:
        if n_first < 1:
            raise InputError(f"--align-first must be >= 1, got {n_first}")
        p_est, p_gt = p_est[:n_first], p_gt[:n_first]
    n = p_est.shape[0]
    if n < MIN_POSES[mode]:
        raise InputError(
            f"alignment '{mode}' needs at least {MIN_POSES[mode]} matched poses, got {n} "
            "(check --t-max-diff and --t-offset, or use --align none)"
        )
    if mode == "none":
        return Alignment(mode, np.eye(3), np.zeros(3), 1.0)
    if mode == "posyaw":
        R, t = posyaw(p_est, p_gt)
        return Alignment(mode, R, t, 1.0)
    R, t, s = umeyama(p_est, p_gt, with_scale=(mode == "sim3"))
    if not (np.isfinite(s) and s > 0):
        raise InputError(f"sim3 alignment gave scale {s}: the estimate's positions do not spread out")
    return Alignment(mode, R, t, s)
