"""How well a sequence's pressure sensor can tell mono scale, at best.

Mono + IMU + pressure gets its metric scale from the heave the pressure sensor sees (where the
vehicle's accelerations are as small as the accelerometer's bias, the IMU gives none). This
bench asks the best case: given the TRUE shape of the trajectory, fit the measured depth of the
first T seconds as  depth = c - s * (z - z0)  (c free: the surface is unknown) and print the
scale s with its 1-sigma from the fit's residuals. An estimator can only do worse: its own
vertical shape is noisy, and the scale reaches the horizontal through the elevation of the
direction of travel (bench_motion_direction.py).

Reads the sequence with the project's ASL reader (pressure0/data.csv and the ground truth).

  .venv/bin/python bench/bench_scale_observability.py SEQ [SEQ ...] [--windows 3 5 10 20]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hybrid_vio.io.asl import AslSequence  # noqa: E402


def scale_fit(
    t_ns: np.ndarray, depth_m: np.ndarray, gt_t_ns: np.ndarray, gt_z_m: np.ndarray, window_s: float
) -> tuple[float, float, float]:
    """(s, sigma_s, rms heave) over the first window_s seconds of pressure."""
    m = (t_ns - t_ns[0]) < window_s * 1e9
    z = np.interp(t_ns[m], gt_t_ns, gt_z_m)
    A = np.stack([-(z - z[0]), np.ones(m.sum())], 1)
    sol, *_ = np.linalg.lstsq(A, depth_m[m], rcond=None)
    resid = depth_m[m] - A @ sol
    sigma = np.sqrt(np.linalg.inv(A.T @ A)[0, 0]) * resid.std(ddof=2)
    return float(sol[0]), float(sigma), float(z.std())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sequences", type=Path, nargs="+")
    ap.add_argument("--windows", type=float, nargs="+", default=[3.0, 5.0, 10.0, 20.0], help="seconds from the start")
    a = ap.parse_args(argv)
    for seq in a.sequences:
        reader = AslSequence(seq)
        gt = reader.groundtruth
        samples = [p for p in reader.iter_pressure() if p.depth_m is not None]
        if gt is None or not samples:
            raise SystemExit(f"{seq}: needs mav0/state_groundtruth_estimate0 and depths in mav0/pressure0")
        t = np.array([p.t_ns for p in samples], np.int64)
        depth = np.array([p.depth_m for p in samples])
        cells = []
        for w in a.windows:
            s, sig, heave = scale_fit(t, depth, gt.t_ns, gt.p_w[:, 2], w)
            cells.append(f"{w:g} s: {s:.3f} +- {sig:.3f} (heave rms {100 * heave:.1f} cm)")
        print(f"{seq.name}: scale from pressure with the true shape  " + " | ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
