"""Real IMU check (issue 7, acceptance 4): GTSAM pre-integration of the REAL EuRoC V1_01 IMU
(200 Hz) over 1-s windows, started from ground-truth states, against the real ground truth.

Biases are estimated at rest from the first second (the platform is still there):
gyro bias = mean angular rate; accelerometer bias = mean specific force minus gravity rotated
into the body with the ground-truth attitude. Each window's start state (R, p, v) comes from
the ground truth (velocity by central differences of its 20 Hz positions); the prediction
uses the runtime's own pre-integration (hybrid_vio.runtime.native.preintegrate_asl_imu).

  .venv/bin/python bench/bench_real_imu.py [--data ../shared/data/euroc_v101_micro]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

G_W = np.array([0.0, 0.0, -9.81])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "euroc_v101_micro")
    ap.add_argument("--window-s", type=float, default=1.0)
    ap.add_argument("--step-s", type=float, default=2.0, help="spacing of the window starts")
    a = ap.parse_args()

    from hybrid_vio.io.trajectory_formats import read_tum
    from hybrid_vio.runtime import native

    imu_csv = a.data / "mav0" / "imu0" / "data.csv"
    gt = read_tum(a.data / "V101_groundtruth_tum.txt")
    t_imu, gyro, accel = native.read_asl_imu(str(imu_csv))
    R_gt = Rotation.from_quat(gt.q_w_xyzw)
    # Biases at rest: the first second.
    rest = (t_imu >= gt.t_ns[0]) & (t_imu < gt.t_ns[0] + 1_000_000_000)
    b_g = gyro[rest].mean(axis=0)
    R0 = R_gt[0]
    b_a = accel[rest].mean(axis=0) - R0.inv().apply(-G_W)
    print(f"biases at rest: b_g {np.round(b_g, 5)} rad/s, b_a {np.round(b_a, 4)} m/s^2")
    v_gt = np.gradient(gt.p_w, gt.t_s, axis=0)
    errs_p, errs_r = [], []
    win = int(a.window_s * 1e9)
    starts = np.arange(gt.t_ns[0] + 2_000_000_000, min(gt.t_ns[-1], t_imu[-1]) - win, int(a.step_s * 1e9))
    for t0 in starts:
        i = int(np.argmin(np.abs(gt.t_ns - t0)))
        j = int(np.argmin(np.abs(gt.t_ns - (gt.t_ns[i] + win))))
        t0, t1 = int(gt.t_ns[i]), int(gt.t_ns[j])
        r = native.preintegrate_asl_imu(str(imu_csv), t0, t1, bias_accel=list(b_a), bias_gyro=list(b_g))
        dt = r["dt_s"]
        Ri = R_gt[i]
        dR = Rotation.from_rotvec(r["delta_rotvec_rad"])
        p_pred = gt.p_w[i] + v_gt[i] * dt + 0.5 * G_W * dt * dt + Ri.apply(r["delta_p_m"])
        R_pred = Ri * dR
        errs_p.append(np.linalg.norm(p_pred - gt.p_w[j]))
        errs_r.append(np.degrees((R_pred.inv() * R_gt[j]).magnitude()))
    errs_p, errs_r = np.array(errs_p), np.array(errs_r)
    print(f"{len(errs_p)} windows of {a.window_s:.1f} s over {gt.t_s[-1] - gt.t_s[0]:.0f} s of real motion")
    print(f"position error  median {np.median(errs_p):.4f} m  p90 {np.percentile(errs_p, 90):.4f} m  max {errs_p.max():.4f} m")
    print(f"rotation error  median {np.median(errs_r):.4f} deg  p90 {np.percentile(errs_r, 90):.4f} deg  max {errs_r.max():.4f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
