"""Trajectory file formats: TUM (exact ns), EuRoC ground-truth CSV and ASL folders, AQUALOC
COLMAP ground truth joined with an image csv, KITTI poses + times; TUM writer."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hybrid_vio.errors import InputError
from hybrid_vio.eval.perturb import lissajous
from hybrid_vio.io.trajectory_formats import (
    detect_format,
    read_aqualoc_colmap,
    read_kitti,
    read_trajectory,
    read_tum,
    write_tum,
)

EUROC_HEADER = (
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
    "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]\n"
)


def test_tum_round_trip_keeps_every_nanosecond(tmp_path):
    tr = lissajous(200, 20.0)
    tr = type(tr)(tr.t_ns + np.arange(200) * 7, tr.p_w, tr.q_w_xyzw)  # odd ns a float64 would lose
    path = tmp_path / "sub" / "t.tum"
    write_tum(path, tr)
    back = read_tum(path)
    np.testing.assert_array_equal(back.t_ns, tr.t_ns)
    np.testing.assert_allclose(back.p_w, tr.p_w, atol=1e-9)
    np.testing.assert_allclose(np.abs((back.q_w_xyzw * tr.q_w_xyzw).sum(1)), 1.0, atol=1e-9)
    assert [p.name for p in path.parent.iterdir()] == ["t.tum"]  # no temporary left behind


def test_tum_decimal_seconds_are_exact(tmp_path, euroc_micro):
    tr = read_tum(euroc_micro / "V101_groundtruth_tum.txt")
    assert len(tr) == 2895
    assert tr.t_ns[0] == 1403715273262140000  # '1403715273.26214' parsed as decimal text
    assert tr.frame == "b"


def _write_euroc(path, tr, extra=True):
    q_wxyz = np.roll(tr.q_w_xyzw, 1, axis=1)
    with open(path, "w") as f:
        f.write(EUROC_HEADER)
        for t, p, q in zip(tr.t_ns, tr.p_w, q_wxyz):
            tail = ",0.1,0.2,0.3,0,0,0,0,0,0" if extra else ""
            f.write(f"{t},{p[0]:.9f},{p[1]:.9f},{p[2]:.9f},{q[0]:.9f},{q[1]:.9f},{q[2]:.9f},{q[3]:.9f}{tail}\n")


def test_euroc_csv_converts_wxyz_and_reads_asl_folder(tmp_path):
    tr = lissajous(50, 200.0)
    d = tmp_path / "V101" / "mav0" / "state_groundtruth_estimate0"
    d.mkdir(parents=True)
    _write_euroc(d / "data.csv", tr)
    for arg in (d / "data.csv", tmp_path / "V101", tmp_path / "V101" / "mav0"):
        back = read_trajectory(arg)
        np.testing.assert_array_equal(back.t_ns, tr.t_ns)
        np.testing.assert_allclose(back.q_w_xyzw, tr.q_w_xyzw, atol=1e-8)
        np.testing.assert_allclose(back.v_w, np.tile([0.1, 0.2, 0.3], (50, 1)))
    assert detect_format(d / "data.csv") == "euroc"


def test_aqualoc_colmap_joins_by_image_row_and_sorts(tmp_path, euroc_micro):
    """A real image csv (EuRoC cam0/data.csv: '#timestamp [ns],filename', the AQUALOC layout)."""
    img_csv = euroc_micro / "mav0" / "cam0" / "data.csv"
    stamps = [int(line.split(",")[0]) for line in img_csv.read_text().splitlines() if line[:1].isdigit()]
    rot = Rotation.from_rotvec([[0.1 * k, 0.0, 0.2] for k in range(4)]).as_quat()
    gt = tmp_path / "new_archaeo_colmap_traj_sequence_01.txt"
    lines = ["img_number tx ty tz qx qy qz qw"]  # a header without '#', as some releases have
    for k, img in enumerate([20, 0, 10, 30]):  # COLMAP's own order
        q = rot[k]
        lines.append(f"{img} {k}.0 {2 * k}.0 0.5 {q[0]} {q[1]} {q[2]} {q[3]}")
    gt.write_text("\n".join(lines) + "\n")
    assert detect_format(gt) == "aqualoc"
    tr = read_trajectory(gt, images=img_csv)
    assert tr.frame == "c0"
    np.testing.assert_array_equal(tr.t_ns, [stamps[0], stamps[10], stamps[20], stamps[30]])
    np.testing.assert_allclose(tr.p_w[:, 0], [1.0, 2.0, 0.0, 3.0])
    with pytest.raises(InputError, match="give the image csv"):
        read_trajectory(gt)
    bad = tmp_path / "colmap_bad.txt"
    bad.write_text("999 0 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match=r"line 1: column .img_number. value 999 points past the last image .45 images"):
        read_aqualoc_colmap(bad, img_csv)


def test_kitti_poses_with_times(tmp_path):
    tr = lissajous(30, 10.0)
    R = Rotation.from_quat(tr.q_w_xyzw).as_matrix()
    M = np.concatenate([R, tr.p_w[:, :, None]], axis=2).reshape(-1, 12)
    poses, times = tmp_path / "00.txt", tmp_path / "times.txt"
    np.savetxt(poses, M, fmt="%.12e")
    t_rel = (tr.t_ns - tr.t_ns[0]) * 1e-9
    np.savetxt(times, t_rel, fmt="%.6e")
    assert detect_format(poses) == "kitti"
    back = read_trajectory(poses, times=times)
    np.testing.assert_array_equal(back.t_ns, np.rint(t_rel * 1e9).astype(np.int64))
    np.testing.assert_allclose(back.p_w, tr.p_w, atol=1e-9)
    np.testing.assert_allclose(Rotation.from_quat(back.q_w_xyzw).as_matrix(), R, atol=1e-9)
    np.savetxt(times, t_rel[:-1], fmt="%.6e")
    with pytest.raises(InputError, match="29 stamps for 30 poses"):
        read_kitti(poses, times)
    M[3, 0] = 2.0  # not a rotation any more
    np.savetxt(poses, M, fmt="%.12e")
    np.savetxt(times, t_rel, fmt="%.6e")
    with pytest.raises(InputError, match="line 4: the 3x3 part is not a rotation"):
        read_kitti(poses, times)


def test_folder_without_groundtruth_is_refused(tmp_path):
    with pytest.raises(InputError, match="ASL sequence"):
        read_trajectory(tmp_path)


def test_tum_written_with_commas_is_read_as_tum(tmp_path):
    path = tmp_path / "est.csv"
    path.write_text("#t,x,y,z,qx,qy,qz,qw\n1.5,0,0,0,0,0,0,1\n2.25,1,0,0,0,0,0,1\n")
    assert detect_format(path) == "tum"
    assert read_trajectory(path).t_ns.tolist() == [1_500_000_000, 2_250_000_000]
