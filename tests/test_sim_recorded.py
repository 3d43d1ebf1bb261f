"""The simulator's recorded pattern: a real vehicle's path placed over the floor
(hybrid_vio/sim/trajectory.py, recorded_survey), from a TUM file or AQUALOC's ground truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import SHARED_DATA

from hybrid_vio.errors import InputError
from hybrid_vio.sim.config import load_scene
from hybrid_vio.sim.simulate import build_world
from hybrid_vio.sim.trajectory import make_survey


def _scene_along(tmp_path, rows: np.ndarray, size_m=(26.0, 14.0)):
    path = tmp_path / "path.tum"
    np.savetxt(path, rows, fmt="%.6f")
    scene = load_scene("harbor_aqualoc")
    traj = dataclasses.replace(scene.trajectory, recorded_path=str(path), recorded_frame_rate_hz=0.0)
    return dataclasses.replace(scene, trajectory=traj, seabed=dataclasses.replace(scene.seabed, size_m=size_m))


def _ellipse_rows(n: int = 400, a_m: float = 8.0, b_m: float = 3.0) -> np.ndarray:
    """An ellipse flown in 200 s in a tilted world whose z points down, camera looking down."""
    t = np.linspace(0.0, 200.0, n)
    ang = 2 * np.pi * t / 200.0
    p_local = np.stack([a_m * np.cos(ang), b_m * np.sin(ang), 0.2 * np.sin(3 * ang)], axis=1)
    tilt = np.array([[1, 0, 0], [0, np.cos(2.5), -np.sin(2.5)], [0, np.sin(2.5), np.cos(2.5)]])  # z ~ down
    p_w = p_local @ tilt.T + [5.0, -2.0, 7.0]
    q_identity = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))  # the camera's z (optical axis) = world z = down
    return np.column_stack([t, p_w, q_identity])


def test_a_recorded_path_is_centred_level_and_keeps_its_shape(tmp_path):
    scene = _scene_along(tmp_path, _ellipse_rows())
    traj = make_survey(scene.trajectory, scene.seabed, 150.0, seed=1)
    p = traj.position(np.linspace(0.0, 150.0, 600))
    centre = 0.5 * (p[:, :2].max(axis=0) + p[:, :2].min(axis=0))
    assert np.ptp(p[:, 0]) == pytest.approx(16.0, abs=0.6) and np.ptp(p[:, 1]) == pytest.approx(6.0, abs=0.6)
    assert np.allclose(centre, [13.0, 7.0], atol=0.6)
    # up is away from where the camera looks: the heave stays about the altitude, not mirrored far off
    assert np.abs(p[:, 2] - scene.trajectory.altitude_m).max() < 0.35
    speed = np.linalg.norm(traj.velocity(np.linspace(5.0, 145.0, 200)), axis=1)
    assert speed.mean() == pytest.approx(2 * np.pi * np.sqrt(0.5 * (8.0**2 + 3.0**2)) / 200.0, rel=0.15)


def test_a_recorded_path_too_large_for_the_floor_is_refused(tmp_path):
    scene = _scene_along(tmp_path, _ellipse_rows(), size_m=(12.0, 14.0))
    with pytest.raises(InputError, match=r"recorded path spans 16\.\d x 6\.\d m.*size_m is \[12\.0, 14\.0\]"):
        build_world(scene, 1, 10.0, render=False)


def test_a_missing_recorded_path_names_the_file(tmp_path):
    scene = load_scene("harbor_aqualoc")
    bad = dataclasses.replace(scene, trajectory=dataclasses.replace(scene.trajectory, recorded_path=str(tmp_path / "nope.txt")))
    with pytest.raises(InputError, match=r"harbor_aqualoc: trajectory: recorded_path .*nope\.txt is not a file"):
        build_world(bad, 1, 10.0, render=False)


def test_harbor_aqualoc_flies_the_real_rov_path_over_the_floor():
    if not (SHARED_DATA / "aqualoc_harbor01_gt" / "sequence_01_gt.txt").is_file():
        pytest.skip(f"no AQUALOC harbour 01 ground truth under {SHARED_DATA}")
    scene = load_scene("harbor_aqualoc")
    traj = make_survey(scene.trajectory, scene.seabed, scene.duration_s, seed=1)
    t = np.linspace(0.0, scene.duration_s, 2000)
    p, v = traj.position(t), np.linalg.norm(traj.velocity(t), axis=1)
    lo, hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    assert np.all(lo > 1.0) and np.all(hi < np.asarray(scene.seabed.size_m) - 1.0)
    assert p[:, 2].min() > 0.6  # above the floor (mean height 0, relief 0.25 m)
    # the real vehicle's speed changes, unlike a planned lane's constant speed
    assert 0.15 < np.median(v) < 0.3 and np.percentile(v, 95) > 1.5 * np.percentile(v, 10)
    path_m = np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))
    assert 45.0 < path_m < 60.0  # the recording's ~53 m
