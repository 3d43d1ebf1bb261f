"""`hvio eval traj`: acceptance 2 (real EuRoC ground truth against perturbed copies of itself
gives the perturbation back) and acceptance 4 (each bad input: message and exit code 1)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from hybrid_vio.cli.main import main
from hybrid_vio.eval.perturb import Perturbation, lissajous, perturb
from hybrid_vio.io.trajectory_formats import read_tum, write_tum
from hybrid_vio.trajectory import Trajectory


def _eval(capsys, gt, est, *extra) -> dict:
    out = est.parent / "out.json"
    code = main(["eval", "traj", "--gt", str(gt), "--est", str(est), "--json", str(out), *extra])
    text = capsys.readouterr()
    assert code == 0, text.err
    assert "alignment:" in text.out and "t_max_diff" in text.out and "units:" in text.out  # the header
    return json.loads(out.read_text())


@pytest.fixture
def real_gt(euroc_micro):
    return euroc_micro / "V101_groundtruth_tum.txt"


def _perturbed(tmp_path, real_gt, pert, name="est.tum"):
    path = tmp_path / name
    write_tum(path, perturb(read_tum(real_gt), pert))
    return path


def test_constant_offset_unaligned_gives_its_length(tmp_path, real_gt, capsys):
    est = _perturbed(tmp_path, real_gt, Perturbation(translation_m=(0.3, -0.4, 0.0)))
    r = _eval(capsys, real_gt, est, "--align", "none")
    assert r["poses"]["matched"] == 2895
    for k in ("rmse", "mean", "median", "min", "max"):
        assert r["ate_trans_m"][k] == pytest.approx(0.5, abs=1e-6)
    assert r["rpe"][0]["trans_m"]["max"] < 1e-6  # a constant offset has no relative error
    assert r["gt_path_length_m"] == pytest.approx(read_tum(real_gt).path_length_m(), rel=1e-9)


def test_se3_alignment_undoes_a_rigid_motion_and_leaves_the_noise(tmp_path, real_gt, capsys):
    sigma = 0.02
    est = _perturbed(
        tmp_path, real_gt, Perturbation(rotvec_rad=(0.05, -0.02, 0.9), translation_m=(3, -1, 0.5), position_noise_m=sigma, seed=11)
    )
    r = _eval(capsys, real_gt, est, "--align", "se3")
    # isotropic noise of sigma per axis: rmse -> sigma * sqrt(3) (2895 samples: within 3 %)
    assert r["ate_trans_m"]["rmse"] == pytest.approx(sigma * np.sqrt(3), rel=0.03)
    assert r["alignment"]["yaw_deg"] == pytest.approx(-np.degrees(0.9), abs=0.2)
    unaligned = _eval(capsys, real_gt, est, "--align", "none")
    assert unaligned["ate_trans_m"]["rmse"] > 1.0


def test_sim3_gives_the_scale_back(tmp_path, real_gt, capsys):
    est = _perturbed(tmp_path, real_gt, Perturbation(scale=1.25, rotvec_rad=(0.1, 0.2, -0.4), translation_m=(1, 2, 3)))
    r = _eval(capsys, real_gt, est, "--align", "sim3")
    assert r["alignment"]["scale"] == pytest.approx(1 / 1.25, abs=1e-6)
    assert r["ate_trans_m"]["rmse"] < 1e-6
    assert r["ate_rot_rad"]["max"] < 1e-6
    se3 = _eval(capsys, real_gt, est, "--align", "se3")
    assert se3["ate_trans_m"]["rmse"] > 0.1  # SE(3) cannot absorb a scale error


def test_time_offset_is_found_with_t_offset(tmp_path, real_gt, capsys):
    est = _perturbed(tmp_path, real_gt, Perturbation(time_offset_s=0.5))
    r = _eval(capsys, real_gt, est, "--t-offset", "-0.5", "--align", "none")
    assert r["poses"]["matched"] == 2895 and r["ate_trans_m"]["max"] < 1e-6
    # without it, 0.5 s is exactly 10 frames at 20 Hz: every pose meets the truth of 0.5 s earlier
    r = _eval(capsys, real_gt, est, "--align", "none")
    assert r["poses"]["matched"] == 2895 - 10 and r["ate_trans_m"]["rmse"] > 0.05


def test_orientation_error_is_given_back(tmp_path, real_gt, capsys):
    angle = np.radians(2.0)
    est = _perturbed(tmp_path, real_gt, Perturbation(body_rotvec_rad=(0.0, angle, 0.0)))
    r = _eval(capsys, real_gt, est, "--align", "none")
    assert r["ate_rot_rad"]["min"] == pytest.approx(angle, abs=1e-6)
    assert r["ate_rot_rad"]["max"] == pytest.approx(angle, abs=1e-6)
    assert r["ate_trans_m"]["max"] < 1e-6


def test_posyaw_absorbs_yaw_and_translation_but_not_tilt(tmp_path, real_gt, capsys):
    yaw_only = _perturbed(tmp_path, real_gt, Perturbation(rotvec_rad=(0, 0, 1.1), translation_m=(2, -3, 1)), "a.tum")
    r = _eval(capsys, real_gt, yaw_only, "--align", "posyaw")
    assert r["ate_trans_m"]["rmse"] < 1e-6 and r["alignment"]["yaw_deg"] == pytest.approx(-np.degrees(1.1), abs=1e-6)
    tilted = _perturbed(tmp_path, real_gt, Perturbation(rotvec_rad=(0.05, 0, 1.1)), "b.tum")
    assert _eval(capsys, real_gt, tilted, "--align", "posyaw")["ate_trans_m"]["rmse"] > 0.01
    assert _eval(capsys, real_gt, tilted, "--align", "se3")["ate_trans_m"]["rmse"] < 1e-6


def test_plot_is_written(tmp_path, real_gt, capsys):
    est = _perturbed(tmp_path, real_gt, Perturbation(position_noise_m=0.05, drift_m_per_s=(0.002, 0, 0)))
    png = tmp_path / "p.png"
    _eval(capsys, real_gt, est, "--plot", str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_asl_folder_as_ground_truth(tmp_path, capsys):
    tr = lissajous(300, 20.0)
    d = tmp_path / "V101" / "mav0" / "state_groundtruth_estimate0"
    d.mkdir(parents=True)
    q = np.roll(tr.q_w_xyzw, 1, axis=1)
    rows = [f"{t},{p[0]},{p[1]},{p[2]},{a[0]},{a[1]},{a[2]},{a[3]}" for t, p, a in zip(tr.t_ns, tr.p_w, q)]
    (d / "data.csv").write_text("#timestamp,p_x,p_y,p_z,q_w,q_x,q_y,q_z\n" + "\n".join(rows) + "\n")
    est = tmp_path / "est.tum"
    write_tum(est, perturb(tr, Perturbation(translation_m=(0, 0, 0.1))))
    r = _eval(capsys, tmp_path / "V101", est, "--align", "none")
    assert r["ate_trans_m"]["rmse"] == pytest.approx(0.1, abs=1e-6)


# ---- acceptance 4: bad input -------------------------------------------------------------------


def _fails(capsys, *argv) -> str:
    code = main(["eval", "traj", *argv])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "Traceback" not in err
    return err


@pytest.fixture
def pair_files(tmp_path):
    gt = lissajous(400, 20.0, seed=3)
    g = tmp_path / "gt.tum"
    write_tum(g, gt)
    return gt, g


def _write_lines(path, lines):
    path.write_text("# t x y z qx qy qz qw\n" + "\n".join(lines) + "\n")
    return path


def test_no_overlap_names_both_ranges_and_guesses_an_offset(tmp_path, pair_files, capsys):
    gt, g = pair_files
    est = tmp_path / "est.tum"
    write_tum(est, perturb(gt, Perturbation(time_offset_s=100.0)))
    err = _fails(capsys, "--gt", str(g), "--est", str(est))
    t0 = gt.t_s[0]
    assert f"{t0:.3f} s to {gt.t_s[-1]:.3f} s" in err and f"{t0 + 100:.3f} s" in err
    assert "offset" in err and "--t-offset -100.000" in err


def test_no_overlap_guesses_ns_against_s(tmp_path, pair_files, capsys):
    gt, g = pair_files
    est = tmp_path / "est.tum"  # stamps divided by 1e9 once too often
    write_tum(est, Trajectory(gt.t_ns // 1_000_000_000 + np.arange(len(gt)), gt.p_w, gt.q_w_xyzw))
    err = _fails(capsys, "--gt", str(g), "--est", str(est))
    assert "nanoseconds where seconds are expected" in err


def test_nanoseconds_in_a_tum_file_are_named(tmp_path, pair_files, capsys):
    gt, g = pair_files
    est = _write_lines(tmp_path / "est.tum", [f"{t} {p[0]} {p[1]} {p[2]} 0 0 0 1" for t, p in zip(gt.t_ns, gt.p_w)])
    err = _fails(capsys, "--gt", str(g), "--est", str(est))
    assert f"{est}: line 2" in err and "looks like nanoseconds" in err


def test_too_few_matches_for_the_alignment(tmp_path, pair_files, capsys):
    gt, g = pair_files
    est = tmp_path / "est.tum"
    write_tum(est, gt.subset(np.array([5, 9])))
    err = _fails(capsys, "--gt", str(g), "--est", str(est), "--align", "se3")
    assert "alignment 'se3' needs at least 3 matched poses, got 2" in err
    err = _fails(capsys, "--gt", str(g), "--est", str(est), "--align", "sim3")
    assert "'sim3' needs at least 3" in err


@pytest.mark.parametrize(
    "bad,expect",
    [
        ("1403715274.0 nan 0 0 0 0 0 1", "line 3: pose is not finite"),
        ("1403715274.0 0 inf 0 0 0 0 1", "line 3: pose is not finite"),
        ("1403715274.0 0 0 0 0 0 0.5 0.5", "line 3: quaternion [0.0, 0.0, 0.5, 0.5] has norm 0.707107, not 1"),
        ("1403715270.0 0 0 0 0 0 0 1", "line 3: timestamp goes back (1403715273.000000000 s on line 2"),
        ("1403715274.0 0 0 0 0 0 1", "line 3: expected 8 columns"),
        ("1403715274.0 0 0 zero 0 0 0 1", "line 3: pose values"),
    ],
)
def test_bad_lines_are_named(tmp_path, pair_files, capsys, bad, expect):
    _, g = pair_files
    est = _write_lines(tmp_path / "est.tum", ["1403715273.0 0 0 0 0 0 0 1", bad, "1403715275.0 0 0 0 0 0 0 1"])
    err = _fails(capsys, "--gt", str(g), "--est", str(est))
    assert str(est) in err and expect in err


def test_missing_file(tmp_path, pair_files, capsys):
    _, g = pair_files
    err = _fails(capsys, "--gt", str(g), "--est", str(tmp_path / "nope.tum"))
    assert "nope.tum: no such file" in err


def test_bad_rpe_delta(tmp_path, pair_files, capsys):
    _, g = pair_files
    assert main(["eval", "traj", "--gt", str(g), "--est", str(g), "--rpe", "ten"]) == 2  # a bad command line
    err = capsys.readouterr().err
    assert "argument --rpe: 'ten': expected a frame count like '1f'" in err and "Traceback" not in err
    assert "finds no pose pair" in _fails(capsys, "--gt", str(g), "--est", str(g), "--rpe", "1000m")


def test_exit_code_and_no_traceback_from_the_real_program(tmp_path, pair_files):
    _, g = pair_files
    est = _write_lines(tmp_path / "est.tum", ["1403715273.0 0 0 0 0 0 0 1", "1403715272.0 0 0 0 0 0 0 1"])
    p = subprocess.run(
        [sys.executable, "-m", "hybrid_vio.cli.main", "eval", "traj", "--gt", str(g), "--est", str(est)], capture_output=True, text=True
    )
    assert p.returncode == 1
    assert "Traceback" not in p.stderr and "hvio eval: error:" in p.stderr and "line 3: timestamp goes back" in p.stderr


def test_rpe_gives_drift_rates_back(tmp_path, real_gt, capsys):
    """Position drift v and heading drift w: over one 50 ms frame every pair errs by |v| dt and w dt."""
    dt = 0.05  # the ground truth is 20 Hz
    est = _perturbed(tmp_path, real_gt, Perturbation(drift_m_per_s=(0.003, 0.0, 0.004)), "v.tum")
    r = _eval(capsys, real_gt, est, "--align", "none", "--rpe", "1f")["rpe"][0]["trans_m"]
    assert r["min"] == pytest.approx(0.005 * dt, abs=1e-9) and r["max"] == pytest.approx(0.005 * dt, abs=1e-9)
    est = _perturbed(tmp_path, real_gt, Perturbation(yaw_drift_rad_per_s=0.002), "w.tum")
    r = _eval(capsys, real_gt, est, "--align", "none", "--rpe", "1f", "--rpe", "10f")["rpe"]
    for k, frames in enumerate((1, 10)):
        assert r[k]["rot_rad"]["min"] == pytest.approx(0.002 * dt * frames, abs=1e-8)
        assert r[k]["rot_rad"]["max"] == pytest.approx(0.002 * dt * frames, abs=1e-8)
