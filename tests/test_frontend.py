"""The C++ front-end through the extension: real EuRoC stereo against its calibration
(issue 6, acceptance 3), degenerate frames (acceptance 5), camera models against OpenCV, and the
bench's truth computation on a synthetic sequence with known poses and depth."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from hybrid_vio import _runtime as rt
from hybrid_vio.errors import ConfigError, InputError
from reliability_net.model import EVIDENCE_FEATURES

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = str(REPO / "configs" / "runtime" / "default.yaml")


def _sensor_yaml(path: Path) -> dict:
    text = "\n".join(line for line in path.read_text().splitlines() if not line.startswith("%YAML"))
    return yaml.safe_load(text)


def _calibration(name: str, model: str, dist: list[float]) -> rt.CameraCalibration:
    return rt.CameraCalibration(
        name=name,
        width=752,
        height=480,
        fx=458.654,
        fy=457.296,
        cx=367.215,
        cy=248.375,
        distortion_model=model,
        distortion=dist,
        T_b_c=np.eye(4),
    )


# ---------------------------------------------------------------- acceptance 3: real EuRoC
def test_euroc_stereo_matches_satisfy_the_real_epipolar_constraint(euroc_micro: Path) -> None:
    mav0 = euroc_micro / "mav0"
    y0, y1 = _sensor_yaml(mav0 / "cam0" / "sensor.yaml"), _sensor_yaml(mav0 / "cam1" / "sensor.yaml")
    # Independent of the code under test: the calibration as numpy, OpenCV's undistortion.
    K = [
        np.array([[y["intrinsics"][0], 0, y["intrinsics"][2]], [0, y["intrinsics"][1], y["intrinsics"][3]], [0, 0, 1.0]]) for y in (y0, y1)
    ]
    D = [np.array(y["distortion_coefficients"]) for y in (y0, y1)]
    assert y0["distortion_model"] == "radial-tangential"
    T_b_c0 = np.array(y0["T_BS"]["data"]).reshape(4, 4)
    T_b_c1 = np.array(y1["T_BS"]["data"]).reshape(4, 4)
    T_c1_c0 = np.linalg.inv(T_b_c1) @ T_b_c0
    R, t = T_c1_c0[:3, :3], T_c1_c0[:3, 3]
    E = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ R

    fe = rt.Frontend(
        rt.read_euroc_camera(str(mav0 / "cam0" / "sensor.yaml")), rt.read_euroc_camera(str(mav0 / "cam1" / "sensor.yaml")), DEFAULT_CONFIG
    )
    t0, p0, missing0 = rt.read_asl_images(str(mav0 / "cam0"))
    t1, p1, _ = rt.read_asl_images(str(mav0 / "cam1"))
    assert missing0 == 0 and len(t0) == 45 and list(t0) == list(t1)
    errors, per_frame, depths = [], [], []
    for k in range(0, 45, 3):
        r = fe.process_stereo(int(t0[k]), cv2.imread(p0[k], cv2.IMREAD_GRAYSCALE), cv2.imread(p1[k], cv2.IMREAD_GRAYSCALE))
        assert r["warnings"] == []
        m = r["has_right"]
        per_frame.append(int(m.sum()))
        exact = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
        x0 = cv2.undistortPoints(
            r["uv0"][m].reshape(-1, 1, 2).astype(np.float64), K[0], D[0], R=np.eye(3), P=np.eye(3), criteria=exact
        ).reshape(-1, 2)
        x1 = cv2.undistortPoints(
            r["uv1"][m].reshape(-1, 1, 2).astype(np.float64), K[1], D[1], R=np.eye(3), P=np.eye(3), criteria=exact
        ).reshape(-1, 2)
        h0 = np.c_[x0, np.ones(len(x0))]
        h1 = np.c_[x1, np.ones(len(x1))]
        lines = h0 @ E.T
        errors += (np.abs(np.sum(h1 * lines, axis=1)) / np.linalg.norm(lines[:, :2], axis=1) * K[1][0, 0]).tolist()
        # Triangulated in front of both cameras (the match is a real disparity, not a mirror).
        P0 = np.hstack([np.eye(3), np.zeros((3, 1))])
        P1 = np.hstack([R, t[:, None]])
        X = cv2.triangulatePoints(P0, P1, x0.T, x1.T)
        depths += (X[2] / X[3]).tolist()
    errors = np.array(errors)
    assert np.mean(per_frame) >= 60, per_frame  # of 150 features; part of cam0 is not seen by cam1
    assert np.median(errors) < 1.0, np.median(errors)
    assert np.percentile(errors, 95) < 2.0
    assert np.median(depths) > 0.5 and np.percentile(depths, 5) > 0.1  # V1_01 room: metres away


def test_euroc_tracks_persist_on_the_almost_still_start(euroc_micro: Path) -> None:
    mav0 = euroc_micro / "mav0"
    fe = rt.Frontend(rt.read_euroc_camera(str(mav0 / "cam0" / "sensor.yaml")), None, DEFAULT_CONFIG)
    t0, p0, _ = rt.read_asl_images(str(mav0 / "cam0"))
    first = None
    for k in range(10):
        r = fe.process_mono(int(t0[k]), cv2.imread(p0[k], cv2.IMREAD_GRAYSCALE))
        first = r if first is None else first
    assert first["is_keyframe"]
    survivors = np.isin(first["track_ids"], r["track_ids"]).mean()
    assert survivors > 0.8  # the platform barely moves in these 0.5 s
    length = r["evidence"][:, list(EVIDENCE_FEATURES).index("track_length")]
    assert length.max() == 10
    assert (r["evidence"][:, list(EVIDENCE_FEATURES).index("stereo_residual_px")] == 0).all()  # mono
    assert np.isnan(r["uv1"]).all() and not r["has_right"].any()


# ---------------------------------------------------------------- acceptance 5: degenerate frames
@pytest.mark.parametrize("value", [0, 255, 128])
def test_degenerate_frames_give_zero_features_and_a_warning(value: int) -> None:
    c0 = _calibration("cam0", "radtan", [-0.28, 0.07, 0.0002, 0.00002])
    T = np.eye(4)
    T[0, 3] = 0.11
    c1 = rt.CameraCalibration(
        name="cam1",
        width=752,
        height=480,
        fx=458.654,
        fy=457.296,
        cx=367.215,
        cy=248.375,
        distortion_model="radtan",
        distortion=[-0.28, 0.07, 0.0002, 0.00002],
        T_b_c=T,
    )
    fe = rt.Frontend(c0, c1)
    img = np.full((480, 752), value, np.uint8)
    r = fe.process_stereo(1_000_000_000, img, img)
    assert len(r["track_ids"]) == 0 and r["evidence"].shape == (0, 8)
    assert len(r["warnings"]) == 1 and "degenerate" in r["warnings"][0]
    r = fe.process_mono(1_050_000_000, img)
    assert len(r["track_ids"]) == 0 and "degenerate" in r["warnings"][0]
    with pytest.raises(InputError, match="752x480"):
        fe.process_mono(1_100_000_000, np.zeros((240, 320), np.uint8))


# ---------------------------------------------------------------- camera models and config
@pytest.mark.parametrize(
    "model,dist", [("radtan", [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]), ("equidistant", [-0.0138, 0.0214, -0.0121, 0.0024])]
)
def test_camera_model_matches_opencv(model: str, dist: list[float]) -> None:
    cam = _calibration("cam0", model, dist)
    rng = np.random.default_rng(0)
    z = rng.uniform(0.5, 10, 300)
    p = np.c_[rng.uniform(-0.7, 0.7, 300) * z, rng.uniform(-0.5, 0.5, 300) * z, z]
    K = np.array([[cam.fx, 0, cam.cx], [0, cam.fy, cam.cy], [0, 0, 1.0]])
    if model == "equidistant":
        ref, _ = cv2.fisheye.projectPoints(p.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, np.array(dist))
    else:
        ref, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), K, np.array(dist))
    uv, ok = cam.project(p)
    assert ok.all()
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-6)
    b, ok = cam.unproject(uv)
    assert ok.all()
    np.testing.assert_allclose(b, p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-9)


def test_frontend_config_is_strict(tmp_path: Path) -> None:
    assert rt.frontend_options(DEFAULT_CONFIG) == rt.frontend_options("")
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"base: {DEFAULT_CONFIG}\nfrontend:\n  klt:\n    max_fb_eror_px: 0.5\n")
    with pytest.raises(ConfigError, match="frontend.klt.max_fb_eror_px"):
        rt.frontend_options(str(bad))
    bad.write_text(f"base: {DEFAULT_CONFIG}\nfrontend:\n  detector:\n    max_features: 0\n")
    with pytest.raises(ConfigError, match="detector.max_features"):
        rt.Frontend(_calibration("cam0", "none", []), None, str(bad))


def test_asl_image_list_skips_rows_without_an_image(tmp_path: Path, euroc_micro: Path) -> None:
    cam = tmp_path / "cam0"
    (cam / "data").mkdir(parents=True)
    rows = (euroc_micro / "mav0" / "cam0" / "data.csv").read_text().splitlines()[:4]
    (cam / "data.csv").write_text("\n".join(rows) + "\n")
    for row in rows[1:3]:
        name = row.split(",")[1]
        shutil.copy(euroc_micro / "mav0" / "cam0" / "data" / name, cam / "data" / name)
    t, paths, missing = rt.read_asl_images(str(cam))
    assert len(t) == 2 and missing == 1 and t[0] == int(rows[1].split(",")[0])


# ---------------------------------------------------------------- the bench's measuring code
def test_bench_truth_and_metrics_on_a_synthetic_sequence(tmp_path: Path) -> None:
    from bench.bench_frontend import Truth, evaluate
    from bench.plane_sequence import PlaneSequenceSpec, write_plane_sequence

    seq = write_plane_sequence(
        tmp_path / "plane", PlaneSequenceSpec(n_frames=8, width=320, height=240, fx=200.0, fy=200.0, particles=3, seed=1)
    )
    truth = Truth(seq)
    t = sorted(int(p.stem) for p in (seq / "mav0" / "cam0" / "depth").glob("*.png"))
    uv = np.array([[50.0, 60.0], [160.5, 120.25], [300.0, 200.0]])
    # Lifting and projecting into the same frame gives the pixel back (through depth and poses).
    np.testing.assert_allclose(truth.reproject(truth.lift(t[3], uv), t[3]), uv, atol=1e-2)
    # The world point of a pixel lies on the seabed plane z = 0 (depth in mm: 1 mm tolerance).
    assert np.abs(truth.lift(t[2], uv)[:, 2]).max() < 2e-3

    s = evaluate(seq, DEFAULT_CONFIG)
    assert s["frames"] == 8 and s["features_per_frame_min"] >= 80
    assert s["step_precision_1px"] > 0.95
    assert s["stereo_precision_1px"] > 0.9
    assert s["track_lifetime_mean_frames"] > 3
    assert -1.0 <= s["spearman_weight_vs_error"] <= 1.0
    json.dumps(s)  # the bench writes it as JSON

    # The measure can fail: with every other ground-truth attitude turned by 1 degree, the
    # (correct) tracks disagree with the truth.
    from scipy.spatial.transform import Rotation

    gt = seq / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    lines = gt.read_text().splitlines()
    out = [lines[0]]
    for i, line in enumerate(lines[1:]):
        v = line.split(",")
        if i % 2:
            q = Rotation.from_quat([float(v[5]), float(v[6]), float(v[7]), float(v[4])])
            q = (q * Rotation.from_euler("z", 1.0, degrees=True)).as_quat()
            v[4:8] = [f"{q[3]:.12f}", f"{q[0]:.12f}", f"{q[1]:.12f}", f"{q[2]:.12f}"]
        out.append(",".join(v))
    gt.write_text("\n".join(out) + "\n")
    bad = evaluate(seq, DEFAULT_CONFIG)
    assert bad["step_precision_1px"] < 0.5


def test_evidence_columns_follow_the_learned_models_order() -> None:
    from bench.bench_frontend import EVIDENCE_NAMES

    assert tuple(EVIDENCE_NAMES) == tuple(EVIDENCE_FEATURES)
