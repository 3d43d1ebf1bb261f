"""Motion-direction bench: how well the front-end's tracks give the camera's direction of travel.

For frame pairs GAP frames apart, the tracks both frames share and the TRUE rotation between
them give the translation direction in closed form (the epipolar constraint is linear in t once
R is known: t . (R x_b  x  x_a) = 0, t = the smallest right singular vector). It is compared with
the true direction. Mono scale hangs on this: where the vertical scale comes from pressure, the
horizontal one follows only through the elevation of the direction of travel, so a bias of a
fraction of a degree there is a scale error of many percent on a vehicle heaving a few cm
(harbor_turbid: elevation of travel ~3 deg, so 0.5 deg of bias ~ 17 %).

Needs only the poses and the calibration (no depth maps), so it runs on `hvio simulate --no-depth`
output too. Prints the direction error, the elevation error (bias and scatter) and the slope of
estimated against true elevation (1 = unbiased scale between vertical and horizontal).

  .venv/bin/python bench/bench_motion_direction.py SEQUENCE_DIR --config configs/runtime/harbor_turbid.yaml [--gap 4]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_frontend import Cam, Poses, read_groundtruth  # noqa: E402  (truth independent of hvio)

from hybrid_vio import _runtime as rt  # noqa: E402


def direction_from_tracks(xa: np.ndarray, xb: np.ndarray, R_a_b: np.ndarray) -> np.ndarray:
    """Unit translation of camera b in camera a's frame from normalised points and the rotation."""
    fa = np.hstack([xa, np.ones((len(xa), 1))])
    fb = np.hstack([xb, np.ones((len(xb), 1))]) @ R_a_b.T
    rows = np.cross(fb, fa)
    rows /= np.linalg.norm(rows, axis=1, keepdims=True) + 1e-12  # each track counts once
    return np.linalg.svd(rows)[2][-1]


def evaluate(seq: Path, config: str, gap: int, max_frames: int = 0) -> dict:
    mav0 = seq / "mav0"
    cam = Cam.from_sensor_yaml(mav0 / "cam0" / "sensor.yaml")
    poses = Poses(*read_groundtruth(mav0 / "state_groundtruth_estimate0" / "data.csv"))
    t_all, paths, _ = rt.read_asl_images(str(mav0 / "cam0"))
    rt.set_cv_threads(1)
    fe = rt.Frontend(rt.read_euroc_camera(str(mav0 / "cam0" / "sensor.yaml"), "cam0"), None, config)
    n = len(t_all) if max_frames <= 0 else min(max_frames, len(t_all))
    frames: list[tuple[int, dict[int, np.ndarray]]] = []
    for i in range(n):
        r = fe.process_mono(int(t_all[i]), cv2.imread(paths[i], cv2.IMREAD_GRAYSCALE))
        xn = cam.normalised(r["uv0"]) if len(r["uv0"]) else np.zeros((0, 2))
        frames.append((int(t_all[i]), dict(zip(r["track_ids"].tolist(), xn))))
    err_deg, elev_est, elev_true = [], [], []
    for k in range(0, n - gap, 2):
        (ta, fa), (tb, fb) = frames[k], frames[k + gap]
        ids = [i for i in fa if i in fb]
        Ta, Tb = poses.T_w_b(ta), poses.T_w_b(tb)
        if len(ids) < 20 or Ta is None or Tb is None:
            continue
        T_w_ca, T_w_cb = Ta @ cam.T_b_c, Tb @ cam.T_b_c
        T_a_b = np.linalg.inv(T_w_ca) @ T_w_cb
        t_true = T_a_b[:3, 3] / np.linalg.norm(T_a_b[:3, 3])
        t_est = direction_from_tracks(np.array([fa[i] for i in ids]), np.array([fb[i] for i in ids]), T_a_b[:3, :3])
        t_est = t_est if t_est @ t_true >= 0 else -t_est
        err_deg.append(np.degrees(np.arccos(np.clip(t_est @ t_true, -1, 1))))
        for t, out in ((t_est, elev_est), (t_true, elev_true)):
            d_w = T_w_ca[:3, :3] @ t
            out.append(np.degrees(np.arctan2(d_w[2], np.linalg.norm(d_w[:2]))))
    if len(err_deg) < 3:
        raise SystemExit(f"{seq}: only {len(err_deg)} frame pairs share 20 tracks at gap {gap}")
    e, ee, et = np.array(err_deg), np.array(elev_est), np.array(elev_true)
    return {
        "sequence": str(seq),
        "config": config,
        "gap_frames": gap,
        "pairs": int(len(e)),
        "direction_error_deg_median": float(np.median(e)),
        "direction_error_deg_mean": float(e.mean()),
        "elevation_error_deg_mean": float((ee - et).mean()),
        "elevation_error_deg_std": float((ee - et).std()),
        "true_elevation_deg_std": float(et.std()),
        "elevation_slope": float(np.polyfit(et, ee, 1)[0]),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sequence", type=Path)
    ap.add_argument("--config", default="configs/runtime/default.yaml")
    ap.add_argument("--gap", type=int, default=4, help="frames between the two views of a pair")
    ap.add_argument("--max-frames", type=int, default=0)
    ap.add_argument("--json", type=Path, help="also write the figures here")
    a = ap.parse_args(argv)
    s = evaluate(a.sequence, a.config, a.gap, a.max_frames)
    print(
        f"{a.sequence.name} ({Path(a.config).name}, gap {a.gap}, {s['pairs']} pairs): direction error median "
        f"{s['direction_error_deg_median']:.2f} deg; elevation error {s['elevation_error_deg_mean']:+.2f} "
        f"+- {s['elevation_error_deg_std']:.2f} deg (true elevation spread {s['true_elevation_deg_std']:.2f}); "
        f"slope est/true {s['elevation_slope']:.3f}"
    )
    if a.json:
        a.json.write_text(json.dumps(s, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
