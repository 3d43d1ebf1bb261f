"""Known perturbations of a trajectory, for checking that the metrics give them back (tests,
benchmarks, and users who want to see what a number means). Pure; seeded."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hybrid_vio.trajectory import Trajectory


@dataclass(frozen=True)
class Perturbation:
    scale: float = 1.0  # p -> s R p + t (a Sim(3) of the whole trajectory)
    rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    translation_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    position_noise_m: float = 0.0  # white, per axis
    rotation_noise_rad: float = 0.0  # white, per axis of a right-multiplied rotation vector
    drift_m_per_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # position error growing with time
    yaw_drift_rad_per_s: float = 0.0  # heading error growing with time (about the world z axis)
    body_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant orientation error R_w_b R_d
    time_offset_s: float = 0.0  # added to every stamp
    stamp_jitter_s: float = 0.0  # uniform in [-j, j], stamps kept increasing
    keep_fraction: float = 1.0  # random subset of poses kept
    seed: int = 0


def perturb(traj: Trajectory, pert: Perturbation, source: str = "<perturbed>") -> Trajectory:
    rng = np.random.default_rng(pert.seed)
    n = len(traj)
    t_rel = (traj.t_ns - traj.t_ns[0]).astype(np.float64) * 1e-9
    p = traj.p_w.copy()
    R = Rotation.from_quat(traj.q_w_xyzw)
    if pert.yaw_drift_rad_per_s:
        about_start = Rotation.from_rotvec(np.outer(t_rel * pert.yaw_drift_rad_per_s, [0.0, 0.0, 1.0]))
        p = p[0] + about_start.apply(p - p[0])
        R = about_start * R
    p = p + np.outer(t_rel, pert.drift_m_per_s)
    if pert.position_noise_m:
        p = p + rng.normal(0.0, pert.position_noise_m, (n, 3))
    if any(pert.body_rotvec_rad):
        R = R * Rotation.from_rotvec(pert.body_rotvec_rad)
    if pert.rotation_noise_rad:
        R = R * Rotation.from_rotvec(rng.normal(0.0, pert.rotation_noise_rad, (n, 3)))
    G = Rotation.from_rotvec(pert.rotvec_rad)
    p = pert.scale * G.apply(p) + np.asarray(pert.translation_m)
    R = G * R
    t_ns = traj.t_ns + int(round(pert.time_offset_s * 1e9))
    if pert.stamp_jitter_s:
        t_ns = t_ns + np.rint(rng.uniform(-pert.stamp_jitter_s, pert.stamp_jitter_s, n) * 1e9).astype(np.int64)
    keep = np.ones(n, bool)
    if pert.keep_fraction < 1.0:
        keep = rng.random(n) < pert.keep_fraction
        keep[0] = True
    t_ns, p, q = t_ns[keep], p[keep], R.as_quat()[keep]
    order_ok = np.concatenate([[True], np.diff(t_ns) > 0])  # jitter larger than the spacing: drop
    while not order_ok.all():
        t_ns, p, q = t_ns[order_ok], p[order_ok], q[order_ok]
        order_ok = np.concatenate([[True], np.diff(t_ns) > 0])
    return Trajectory(t_ns, p, q, frame=traj.frame, source=source)


def lissajous(
    n: int, rate_hz: float = 20.0, t0_ns: int = 1_403_715_273_262_140_000, seed: int = 0, source: str = "<lissajous>"
) -> Trajectory:
    """A smooth 3-D trajectory with turning orientation (a vehicle surveying a patch)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    a, b, c = rng.uniform(0.05, 0.2, 3)
    p = np.stack([4.0 * np.sin(a * t), 3.0 * np.sin(b * t + 0.5), 0.8 * np.sin(c * t)], axis=1)
    rv = np.stack([0.15 * np.sin(0.7 * t), 0.1 * np.cos(0.4 * t), 0.3 * t], axis=1)
    t_ns = t0_ns + np.rint(t * 1e9).astype(np.int64)
    return Trajectory(t_ns, p, Rotation.from_rotvec(rv).as_quat(), source=source)
