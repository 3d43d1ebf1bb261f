"""Smooth vehicle trajectories with analytic derivatives: a lawn-mower survey with row overlap,
a loop-closing revisit, and agile segments (fast yaw swings, heave).

Position is a quintic B-spline in time (C^4: acceleration and jerk are continuous, so the IMU
is smooth); orientation is R_w_b = Rz(yaw) Ry(pitch) Rx(roll) with each angle a quintic
B-spline. Velocity, acceleration and body angular rate come from the splines' exact
derivatives, never from finite differences of sampled poses.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import BSpline
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from hybrid_vio.sim.config import SeabedConfig, TrajectoryConfig

DEGREE = 5
CTRL_DT_S = 0.5  # control-point spacing in time (agile swings of 2-3 s survive the smoothing)


def _uniform_spline(ctrl: np.ndarray, dt: float) -> BSpline:
    """Uniform (unclamped) B-spline, valid over [0, (n - DEGREE) * dt]: no end-clamping, so the
    speed near the start is that of the control polygon rather than DEGREE times it."""
    n = len(ctrl)
    knots = (np.arange(n + DEGREE + 1) - DEGREE) * dt
    return BSpline(knots, ctrl, DEGREE, extrapolate=False)


@dataclass
class SmoothTrajectory:
    """T_w_b(t) for t in [0, duration_s] seconds from the start."""

    pos: BSpline  # -> [3]
    euler: BSpline  # -> [3] (roll, pitch, yaw), rad
    duration_s: float

    def __post_init__(self) -> None:
        self.vel = self.pos.derivative(1)
        self.acc = self.pos.derivative(2)
        self.euler_d = self.euler.derivative(1)

    def _t(self, t_s) -> np.ndarray:
        t = np.asarray(t_s, dtype=np.float64)
        if t.size and (t.min() < -1e-12 or t.max() > self.duration_s + 1e-12):
            raise ValueError(f"time outside the trajectory [0, {self.duration_s}] s")
        return np.clip(t, 0.0, self.duration_s)

    def position(self, t_s) -> np.ndarray:
        return self.pos(self._t(t_s))

    def velocity(self, t_s) -> np.ndarray:
        return self.vel(self._t(t_s))

    def acceleration(self, t_s) -> np.ndarray:
        return self.acc(self._t(t_s))

    def rotation(self, t_s) -> Rotation:
        e = self.euler(self._t(t_s))
        return Rotation.from_euler("ZYX", e[..., ::-1])  # intrinsic z-y'-x'' = Rz(yaw) Ry(pitch) Rx(roll)

    def omega_b(self, t_s) -> np.ndarray:
        """Body angular rate from the Euler-angle rates (ZYX kinematics), rad/s."""
        t = self._t(t_s)
        roll, pitch, _ = np.moveaxis(self.euler(t), -1, 0)
        dr, dp, dy = np.moveaxis(self.euler_d(t), -1, 0)
        return np.stack(
            [
                dr - dy * np.sin(pitch),
                dp * np.cos(roll) + dy * np.sin(roll) * np.cos(pitch),
                -dp * np.sin(roll) + dy * np.cos(roll) * np.cos(pitch),
            ],
            axis=-1,
        )

    def matrices(self, t_s) -> np.ndarray:
        t = self._t(t_s)
        T = np.tile(np.eye(4), (t.size, 1, 1))
        T[:, :3, :3] = self.rotation(t).as_matrix().reshape(-1, 3, 3)
        T[:, :3, 3] = self.position(t).reshape(-1, 3)
        return T


def survey_polyline(traj: TrajectoryConfig, seabed: SeabedConfig) -> np.ndarray:
    """Waypoints [M, 2] of the lawn-mower (lanes along x), then the revisit of lane 1; or, for
    pattern circuit, laps around the outline of the lanes (first lane out, last lane back), so
    the start is passed again, with the same heading, once a lap; or, for crosshatch, the lanes
    and then lanes across them."""
    sx, sy = seabed.size_m
    m = traj.margin_m
    x0, x1 = m, sx - m
    ys = m + np.arange(traj.lanes) * traj.lane_spacing_m
    if ys[-1] > sy - m + 1e-9:
        raise ValueError(f"{traj.lanes} lanes at {traj.lane_spacing_m} m do not fit a {sy} m wide region")
    if traj.pattern == "circuit":
        lap = [(x0, ys[0]), (x1, ys[0]), (x1, ys[-1]), (x0, ys[-1])]
        return np.asarray(lap * traj.laps + [(x0, ys[0]), (0.5 * (x0 + x1), ys[0])], dtype=np.float64)
    if traj.pattern == "crosshatch":
        return _crosshatch(x0, x1, ys, traj.lane_spacing_m)
    pts = []
    for k, y in enumerate(ys):
        a, b = (x0, x1) if k % 2 == 0 else (x1, x0)
        pts += [(a, y), (b, y)]
    if traj.revisit:
        # back to the start across the rows, then re-fly the first half of lane 1: a loop closure
        pts += [(x0 + 0.1 * (x1 - x0), ys[0] + 0.5 * (ys[-1] - ys[0])), (x0, ys[0]), (0.5 * (x0 + x1), ys[0])]
    return np.asarray(pts, dtype=np.float64)


def _crosshatch(x0: float, x1: float, ys: np.ndarray, spacing_m: float) -> np.ndarray:
    """The lawn-mower's lanes along x, then lanes along y across all of them (every lane_spacing_m
    of x, each half a spacing beyond the first and last lane): the floor seen again from headings
    90 degrees off (the census's revisits, docs/census.md)."""
    pts = []
    for k, y in enumerate(ys):
        a, b = (x0, x1) if k % 2 == 0 else (x1, x0)
        pts += [(a, y), (b, y)]
    n_cross = max(1, int(np.floor((x1 - x0) / spacing_m)))
    step = (np.arange(n_cross) + 0.5) * (x1 - x0) / n_cross
    xs = x1 - step if len(ys) % 2 == 1 else x0 + step  # from where the last lane ended, back along it
    ends = (ys[-1] + 0.5 * spacing_m, ys[0] - 0.5 * spacing_m)  # the last lane is the top one
    for k, x in enumerate(xs):
        a, b = ends if k % 2 == 0 else ends[::-1]
        pts += [(x, a), (x, b)]
    return np.asarray(pts, dtype=np.float64)


def _planned_lanes(traj: TrajectoryConfig, seabed: SeabedConfig, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The planned pattern's horizontal positions [n, 2] m and yaw [n] rad at CTRL_DT_S."""
    poly = survey_polyline(traj, seabed)
    xy, yaw = _resample(poly, traj.speed_mps * CTRL_DT_S)
    while len(xy) < n:  # repeat the pattern (back and forth) for long dives
        xy = np.concatenate([xy, xy[::-1]])
        yaw = np.concatenate([yaw, yaw[::-1] + np.pi])
    xy, yaw = xy[:n], np.unwrap(yaw[:n])
    # round the lane-end corners and ease the heading changes, as a vehicle's controller does
    # (about 0.15 m/s^2 and 0.3 rad/s peak in the turns of a 0.4 m/s survey)
    xy = gaussian_filter1d(xy, 2.5 / CTRL_DT_S, axis=0, mode="nearest")
    yaw = gaussian_filter1d(yaw, 2.0 / CTRL_DT_S, mode="nearest")
    return xy, yaw


def _resample(poly: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    q = np.arange(0.0, s[-1], step_m)
    xy = np.stack([np.interp(q, s, poly[:, 0]), np.interp(q, s, poly[:, 1])], axis=1)
    idx = np.clip(np.searchsorted(s, q, side="right") - 1, 0, len(seg) - 1)
    d = np.diff(poly, axis=0)[idx]
    return xy, np.arctan2(d[:, 1], d[:, 0])


def shared_data_root() -> Path:
    """The project's shared data folder: $HVIO_SHARED_DATA, else ../shared/data beside the repository."""
    base = os.environ.get("HVIO_SHARED_DATA")
    return Path(base) if base else Path(__file__).resolve().parents[3] / "shared" / "data"


def read_recorded_path(traj: TrajectoryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A real vehicle's recorded poses (``recorded_path``): stamps [N] s, positions [N, 3] m and
    the cameras' optical axes [N, 3], all in the recording's world frame."""
    from hybrid_vio.io.trajectory_formats import colmap_poses_at_rate, read_tum

    path = Path(traj.recorded_path)
    path = path if path.is_absolute() else shared_data_root() / path
    if not path.is_file():
        raise ValueError(f"recorded_path {path} is not a file (HVIO_SHARED_DATA moves the shared data folder)")
    if traj.recorded_frame_rate_hz > 0:
        rec = colmap_poses_at_rate(path, traj.recorded_frame_rate_hz)
    else:
        rec = read_tum(path, frame="c0")
    if len(rec.t_ns) < 8:
        raise ValueError(f"recorded_path {path}: {len(rec.t_ns)} poses, at least 8 needed")
    axes = Rotation.from_quat(rec.q_w_xyzw).apply([0.0, 0.0, 1.0])
    return (rec.t_ns - rec.t_ns[0]) * 1e-9, rec.p_w, axes


def recorded_survey(traj: TrajectoryConfig, seabed: SeabedConfig, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The recorded path placed over the seabed, at CTRL_DT_S: horizontal positions [n, 2] m and
    heave [n] m (up, about the mean depth). The vertical is the path's flattest axis, pointing
    away from where the cameras look on average (a survey camera looks down); x is the path's
    longest extent; the path's centre goes to the seabed's centre. Positions are smoothed over
    1 s before the spline (a reconstructed path's jitter would otherwise reach the IMU)."""
    t_s, p, axes = read_recorded_path(traj)
    centred = p - p.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    up = vt[2] if np.dot(vt[2], axes.mean(axis=0)) < 0 else -vt[2]
    ex = vt[0] - np.dot(vt[0], up) * up
    ex /= np.linalg.norm(ex)
    ey = np.cross(up, ex)
    local = centred @ np.stack([ex, ey, up], axis=1)
    extent = np.ptp(local[:, :2], axis=0) + 2 * traj.margin_m
    if np.any(extent > np.asarray(seabed.size_m)):
        raise ValueError(
            f"recorded path spans {np.ptp(local[:, 0]):.1f} x {np.ptp(local[:, 1]):.1f} m: "
            f"with margin_m {traj.margin_m} it needs a seabed of at least "
            f"{extent[0]:.1f} x {extent[1]:.1f} m, size_m is {list(seabed.size_m)}"
        )
    q = np.arange(0.0, t_s[-1], CTRL_DT_S)
    res = np.stack([np.interp(q, t_s, local[:, k]) for k in range(3)], axis=1)
    while len(res) < n:  # repeat the path (back and forth) for long dives
        res = np.concatenate([res, res[::-1]])
    res = gaussian_filter1d(res[:n], 1.0 / CTRL_DT_S, axis=0, mode="nearest")
    xy = res[:, :2] - local[:, :2].min(axis=0) - 0.5 * np.ptp(local[:, :2], axis=0) + 0.5 * np.asarray(seabed.size_m)
    return xy, res[:, 2]


def _heading_along(xy: np.ndarray) -> np.ndarray:
    """Yaw [n] rad of the direction of travel (a vehicle heads where it goes), unwrapped."""
    d = np.gradient(xy, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def make_survey(traj: TrajectoryConfig, seabed: SeabedConfig, duration_s: float, seed: int, floor_z: float = 0.0) -> SmoothTrajectory:
    """The survey trajectory cut to ``duration_s`` (the pattern repeats if the dive is longer)."""
    rng = np.random.default_rng([seed, 17])
    n_needed = int(np.ceil(duration_s / CTRL_DT_S)) + DEGREE + 1
    if traj.pattern == "recorded":
        xy, heave = recorded_survey(traj, seabed, n_needed)
        yaw = gaussian_filter1d(_heading_along(xy), 2.0 / CTRL_DT_S, mode="nearest")
        z = floor_z + traj.altitude_m + heave
    else:
        xy, yaw = _planned_lanes(traj, seabed, n_needed)
        z = np.full(n_needed, floor_z + traj.altitude_m) + rng.normal(0.0, 0.03, n_needed)
    t = np.arange(n_needed) * CTRL_DT_S
    wob = np.deg2rad(traj.wobble_deg)
    roll = rng.normal(0.0, wob, n_needed)
    pitch = rng.normal(0.0, wob, n_needed)
    if traj.fast_yaw_deg > 0 or traj.heave_m > 0:
        # agile segments: every agile_every_s, one period of a yaw swing and of heave
        phase = t % traj.agile_every_s
        start = 0.1 * traj.agile_every_s
        w = (phase >= start) & (phase < start + traj.fast_yaw_period_s)
        yaw = yaw + np.where(w, np.deg2rad(traj.fast_yaw_deg) * np.sin(2 * np.pi * (phase - start) / traj.fast_yaw_period_s), 0.0)
        h = (phase >= start) & (phase < start + traj.heave_period_s)
        z = z + np.where(h, traj.heave_m * np.sin(2 * np.pi * (phase - start) / traj.heave_period_s), 0.0)
    # the spline runs over [0, (n - DEGREE) * dt]; starts at rest-ish at the first waypoint
    pos = _uniform_spline(np.stack([xy[:, 0], xy[:, 1], z], axis=1), CTRL_DT_S)
    euler = _uniform_spline(np.stack([roll, pitch, yaw], axis=1), CTRL_DT_S)
    span = (n_needed - DEGREE) * CTRL_DT_S
    return SmoothTrajectory(pos, euler, min(duration_s, span))
