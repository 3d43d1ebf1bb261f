"""IMU synthesis from the exact trajectory: specific force (incl. gravity) and angular rate in
the body (= IMU) frame, plus white noise and bias random walk at the rig's densities.

What a sample means. GTSAM's pre-integration (and every ZOH integrator) holds the reading at
t_k constant over [t_k, t_k+1) and rotates it by the rotation at t_k. An instantaneous sample
of the true rate at t_k would then carry an O(dt) error per step. We emit what a real
delta-angle / delta-velocity IMU reports, the mean over its sampling interval:

    omega_k = Log(R_k^T R_k+1) / dt                      (the interval's rotation, as a rate)
    f_k     = R_k^T ((v_k+1 - v_k) / dt - g_w)           (the interval's velocity change, in b_k)

so ZOH integration reproduces R and v exactly at every sample time, and p up to the
trapezoid error dt^3/12 * jerk per step (micrometres over minutes). R, v are the splines'
exact values, not differences of noisy data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_vio.conventions import G_W
from hybrid_vio.sim.config import ImuSimConfig
from hybrid_vio.sim.trajectory import SmoothTrajectory


@dataclass(frozen=True)
class ImuSeries:
    t_s: np.ndarray  # [N] from the start (exactly the ns stamps / 1e9)
    gyro_b_radps: np.ndarray  # [N, 3]
    accel_b_mps2: np.ndarray  # [N, 3]
    b_g: np.ndarray  # [N, 3] true gyro bias at each sample
    b_a: np.ndarray  # [N, 3] true accel bias


def sample_offsets_ns(duration_s: float, rate_hz: float) -> np.ndarray:
    """Sample stamps from the start (int64 ns), keeping one interval inside the trajectory."""
    n = int(np.floor(duration_s * rate_hz + 1e-9))
    return np.rint(np.arange(n + 1) * (1e9 / rate_hz)).astype(np.int64)


def ideal_imu(traj: SmoothTrajectory, t_s: np.ndarray, t_next_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval-mean angular rate and specific force over [t_s, t_next_s) (see the module doc)."""
    dt = (t_next_s - t_s)[:, None]
    R0, R1 = traj.rotation(t_s), traj.rotation(t_next_s)
    gyro = (R0.inv() * R1).as_rotvec() / dt
    dv = traj.velocity(t_next_s) - traj.velocity(t_s)
    accel = R0.inv().apply(dv / dt - G_W)
    return gyro, accel


def synthesize_imu(traj: SmoothTrajectory, cfg: ImuSimConfig, rng: np.random.Generator | None, noise: bool = True) -> ImuSeries:
    off_ns = sample_offsets_ns(traj.duration_s, cfg.rate_hz)
    stamps_s = off_ns * 1e-9  # evaluate at the stamps as written (ns), not at k / rate
    t, t_next = stamps_s[:-1], stamps_s[1:]
    gyro, accel = ideal_imu(traj, t, t_next)
    n = len(t)
    dt = 1.0 / cfg.rate_hz
    if not noise or rng is None:
        z = np.zeros((n, 3))
        return ImuSeries(t, gyro, accel, z, z.copy())
    # discrete white noise sigma = density * sqrt(rate); bias random walk sigma = rw * sqrt(dt)
    bg0 = rng.normal(0.0, cfg.gyro_bias_sigma, 3)
    ba0 = rng.normal(0.0, cfg.accel_bias_sigma, 3)
    bg = bg0 + np.cumsum(rng.normal(0.0, cfg.gyro_random_walk * np.sqrt(dt), (n, 3)), axis=0)
    ba = ba0 + np.cumsum(rng.normal(0.0, cfg.accel_random_walk * np.sqrt(dt), (n, 3)), axis=0)
    gyro_meas = gyro + bg + rng.normal(0.0, cfg.gyro_noise_density * np.sqrt(cfg.rate_hz), (n, 3))
    accel_meas = accel + ba + rng.normal(0.0, cfg.accel_noise_density * np.sqrt(cfg.rate_hz), (n, 3))
    return ImuSeries(t, gyro_meas, accel_meas, bg, ba)


def instantaneous_imu(traj: SmoothTrajectory, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The true instantaneous rate and specific force (for checks; not what the file holds)."""
    R = traj.rotation(t_s)
    return traj.omega_b(t_s), R.inv().apply(traj.acceleration(t_s) - G_W)


__all__ = ["ImuSeries", "synthesize_imu", "ideal_imu", "instantaneous_imu", "sample_offsets_ns"]
