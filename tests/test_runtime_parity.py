"""The C++ extension and the hvio-run program give the same numbers (foundation acc. 4)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from hybrid_vio import __version__
from hybrid_vio.errors import InputError
from hybrid_vio.runtime import hvio_run_path, native

HEADER = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"


def _write_imu(path, t_ns, gyro, accel):
    rows = [HEADER] + [",".join([str(int(t))] + [repr(float(v)) for v in (*g, *a)]) for t, g, a in zip(t_ns, gyro, accel)]
    path.write_text("\n".join(rows) + "\n")


def _hvio_run(*args):
    proc = subprocess.run([hvio_run_path(), *args], capture_output=True, text=True)
    return proc


def test_versions_agree():
    assert native.versions()["hvio_runtime"] == __version__
    proc = _hvio_run("version")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == native.versions()


def test_preintegration_extension_equals_program(tmp_path):
    rng = np.random.default_rng(3)
    n = 600
    t_ns = 1_600_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 5_000_000
    gyro = 0.3 * np.sin(np.linspace(0, 6, n))[:, None] * np.array([1.0, -0.5, 0.8]) + rng.normal(0, 0.01, (n, 3))
    accel = np.array([0.2, -0.1, 9.81]) + rng.normal(0, 0.05, (n, 3))
    imu = tmp_path / "data.csv"
    _write_imu(imu, t_ns, gyro, accel)
    t0, t1 = int(t_ns[10] + 1_234_567), int(t_ns[500])

    from_ext = native.preintegrate_asl_imu(str(imu), t0, t1)
    proc = _hvio_run("preintegrate", "--imu", str(imu), "--t0-ns", str(t0), "--t1-ns", str(t1))
    assert proc.returncode == 0, proc.stderr
    from_prog = json.loads(proc.stdout)
    assert from_prog == from_ext  # same code path: bit-identical after the JSON round trip
    assert from_ext["dt_s"] == pytest.approx((t1 - t0) * 1e-9, abs=1e-12)
    assert np.linalg.norm(from_ext["delta_rotvec_rad"]) > 0.1


def test_cpp_reader_matches_numpy(tmp_path):
    t_ns = 1_600_000_000_000_000_000 + np.arange(50, dtype=np.int64) * 5_000_000
    gyro = np.random.default_rng(1).normal(size=(50, 3))
    accel = np.random.default_rng(2).normal(size=(50, 3))
    imu = tmp_path / "data.csv"
    _write_imu(imu, t_ns, gyro, accel)
    t, g, a = native.read_asl_imu(str(imu))
    np.testing.assert_array_equal(t, t_ns)
    np.testing.assert_array_equal(g, gyro)
    np.testing.assert_array_equal(a, accel)


def test_real_euroc_imu_preintegration_agrees(euroc_micro):
    imu = euroc_micro / "mav0" / "imu0" / "data.csv"
    t, _, _ = native.read_asl_imu(str(imu))
    assert len(t) > 20000  # the whole real V1_01 IMU stream
    t0, t1 = int(t[1000]), int(t[1200])  # 1 s of real motion
    from_ext = native.preintegrate_asl_imu(str(imu), t0, t1)
    proc = _hvio_run("preintegrate", "--imu", str(imu), "--t0-ns", str(t0), "--t1-ns", str(t1))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == from_ext
    assert from_ext["n_samples"] == 200


def test_bad_input_maps_to_typed_error_and_exit_code(tmp_path):
    bad = tmp_path / "data.csv"
    bad.write_text(HEADER + "\n1600000000000000000,0,0,0,0,0,9.8\n1500000000000000000,0,0,0,0,0,9.8\n")
    with pytest.raises(InputError, match="not after"):
        native.read_asl_imu(str(bad))
    proc = _hvio_run("preintegrate", "--imu", str(bad), "--t0-ns", "0", "--t1-ns", "1")
    assert proc.returncode == 1
    assert "not after" in proc.stderr and str(bad) in proc.stderr
    assert _hvio_run("preintegrate", "--imu", str(bad)).returncode == 2
