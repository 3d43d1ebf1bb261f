"""Simulator acceptance 1: the noise-free simulated IMU, integrated by the project's C++
runtime (GTSAM pre-integration), reproduces the ground-truth pose over 10 s to 1 mm / 0.01 deg
(frames, gravity and timing are consistent); the noise matches the rig's densities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hybrid_vio.conventions import G_W
from hybrid_vio.io.asl import AslSequence
from hybrid_vio.sim.config import load_scene
from hybrid_vio.sim.imu import ideal_imu, instantaneous_imu, synthesize_imu
from hybrid_vio.sim.simulate import simulate
from hybrid_vio.sim.trajectory import make_survey


def _preintegration_error(out, span_s: float = 10.0):
    """(position error m, rotation error deg, velocity error m/s) of GTSAM's prediction."""
    from hybrid_vio.runtime import native

    gt = AslSequence(out).groundtruth
    assert gt is not None and gt.v_w is not None
    i = int(np.searchsorted(gt.t_ns, gt.t_ns[0] + 1_000_000_000))
    j = int(np.searchsorted(gt.t_ns, gt.t_ns[i] + int(span_s * 1e9)))
    assert gt.t_ns[j] - gt.t_ns[i] == int(span_s * 1e9)
    r = native.preintegrate_asl_imu(str(out / "mav0" / "imu0" / "data.csv"), int(gt.t_ns[i]), int(gt.t_ns[j]))
    dt = r["dt_s"]
    assert dt == pytest.approx(span_s, abs=1e-9)
    Ri = Rotation.from_quat(gt.q_w_xyzw[i]).as_matrix()
    pi, vi = gt.p_w[i], gt.v_w[i]
    Rj = Ri @ Rotation.from_rotvec(r["delta_rotvec_rad"]).as_matrix()
    vj = vi + G_W * dt + Ri @ np.array(r["delta_v_mps"])
    pj = pi + vi * dt + 0.5 * G_W * dt * dt + Ri @ np.array(r["delta_p_m"])
    rot = np.rad2deg(np.linalg.norm(Rotation.from_matrix(Rj.T @ Rotation.from_quat(gt.q_w_xyzw[j]).as_matrix()).as_rotvec()))
    return float(np.linalg.norm(pj - gt.p_w[j])), float(rot), float(np.linalg.norm(vj - gt.v_w[j]))


@pytest.mark.parametrize("scene_name", ["tank_survey", "harbor_turbid", "pool_repetitive"])
def test_preintegrated_noise_free_imu_recovers_groundtruth(tmp_path, scene_name):
    out = tmp_path / "seq"
    simulate(load_scene(scene_name), seed=3, out_dir=out, duration_s=12.0, imu_noise=False, frames=False)
    p_err, rot_err, v_err = _preintegration_error(out)
    assert p_err < 1e-3, f"position error {p_err * 1e3:.3f} mm"
    assert rot_err < 0.01, f"rotation error {rot_err:.5f} deg"
    assert v_err < 2e-4
    gt = AslSequence(out).groundtruth
    # the motion is not trivial: it turns and moves
    assert gt.path_length_m() > 3.0


def test_agile_residual_is_the_integrators_first_order_term(tmp_path):
    """With 1.7 rad/s yaw swings, GTSAM's tangent-space rotation update (theta += J_r^-1 w dt,
    first order per step) leaves ~3 mm over 10 s at 200 Hz. The simulator is not the cause:
    the error halves when the IMU rate doubles (O(dt)), rotation stays within 0.01 deg."""
    from dataclasses import replace

    scene = load_scene("agile_blur")
    errs = []
    for rate in (200.0, 400.0):
        s = replace(scene, rig=replace(scene.rig, imu=replace(scene.rig.imu, rate_hz=rate)))
        out = tmp_path / f"seq{int(rate)}"
        simulate(s, seed=3, out_dir=out, duration_s=12.0, imu_noise=False, frames=False)
        errs.append(_preintegration_error(out))
    (p200, r200, _), (p400, r400, _) = errs
    assert r200 < 0.01 and r400 < 0.01
    assert p200 < 5e-3 and p400 < 2.5e-3
    assert 1.7 < p200 / p400 < 2.3, f"error ratio {p200 / p400:.2f} is not first order in dt"


def test_interval_mean_samples_are_close_to_instantaneous_rates():
    scene = load_scene("agile_blur")
    traj = make_survey(scene.trajectory, scene.seabed, 20.0, 0)
    t = np.arange(0, 19.0, 0.005)
    g_mean, a_mean = ideal_imu(traj, t, t + 0.005)
    g_inst, a_inst = instantaneous_imu(traj, t + 0.0025)  # mid-interval
    assert np.abs(g_mean - g_inst).max() < 1e-3 and np.abs(a_mean - a_inst).max() < 2e-2
    assert np.abs(g_inst).max() > 0.5  # agile: fast yaw swings


def test_imu_noise_matches_the_densities():
    scene = load_scene("tank_survey")
    traj = make_survey(scene.trajectory, scene.seabed, 30.0, 0)
    cfg = scene.rig.imu
    clean = synthesize_imu(traj, cfg, None, noise=False)
    noisy = synthesize_imu(traj, cfg, np.random.default_rng(5), noise=True)
    white_g = np.diff(noisy.gyro_b_radps - clean.gyro_b_radps - noisy.b_g, axis=0) / np.sqrt(2)
    white_a = np.diff(noisy.accel_b_mps2 - clean.accel_b_mps2 - noisy.b_a, axis=0) / np.sqrt(2)
    assert white_g.std() == pytest.approx(cfg.gyro_noise_density * np.sqrt(cfg.rate_hz), rel=0.05)
    assert white_a.std() == pytest.approx(cfg.accel_noise_density * np.sqrt(cfg.rate_hz), rel=0.05)
    steps = np.diff(noisy.b_a, axis=0)
    assert steps.std() == pytest.approx(cfg.accel_random_walk / np.sqrt(cfg.rate_hz), rel=0.05)


def test_pressure_and_animals_ground_truth(tmp_path):
    import json

    scene = load_scene("harbor_turbid")
    out = tmp_path / "seq"
    simulate(scene, seed=2, out_dir=out, duration_s=5.0, frames=False)
    seq = AslSequence(out)
    gt = seq.groundtruth
    p = list(seq.iter_pressure())
    assert len(p) == pytest.approx(5.0 * scene.rig.pressure.rate_hz, abs=1)
    t = np.array([s.t_ns for s in p])
    z = np.interp(t, gt.t_ns, gt.p_w[:, 2])
    depth = np.array([s.depth_m for s in p])
    resid = depth - (scene.water.surface_z_m - z)
    sigma_m = scene.rig.pressure.noise_pa / (1025.0 * 9.81)
    assert abs(resid.mean()) < 3 * sigma_m and resid.std() == pytest.approx(sigma_m, rel=0.35)
    doc = json.loads((out / "animals.json").read_text())
    animals = doc["animals"]
    assert len(animals) == sum(scene.animals.counts.values())
    for a in animals:
        assert a["class"] in ("sea_cucumber", "sea_urchin", "scallop", "starfish")
        T = np.array(a["T_w_animal"])
        assert T.shape == (4, 4) and np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
        assert 0.01 < a["size_m"]["length"] < 0.3 and all(e > 0 for e in a["extent_m"])
