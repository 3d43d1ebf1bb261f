"""A synthetic stereo sequence with exact truth, in the agreed simulator output layout.

A textured seabed plane (z = 0 in the world) seen by a down-looking stereo rig moving over it;
each pixel's ray is intersected with the plane, so images, depth and poses agree exactly, for
either distortion model. Water is added with the image-formation model of method.md (M7)
plus sensor noise, and optional "marine snow" (bright particles that move independently of the
scene: features on them are wrong by construction).

Layout written (EuRoC / ASL):
  mav0/cam{0,1}/data.csv, data/<t_ns>.png, sensor.yaml
  mav0/cam0/depth/<t_ns>.png          16-bit, depth along the optical axis in mm, 0 = none
  mav0/state_groundtruth_estimate0/data.csv   ns, p xyz, q wxyz, v xyz, bg xyz, ba xyz

This is a test fixture generator for the front-end bench, not the project's simulator.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

DISTORTION = {
    "none": [0.0, 0.0, 0.0, 0.0],
    "radtan": [-0.28, 0.07, 0.0002, 0.00002],  # EuRoC-like
    "equidistant": [-0.013, 0.021, -0.012, 0.0024],  # Kalibr fisheye-like (k1..k4)
}


# OpenCV's default undistortion stops after 5 iterations: far from exact in the corners of a
# strongly distorted image. Truth needs the exact inverse.
_EXACT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)


@dataclass(frozen=True)
class PlaneSequenceSpec:
    n_frames: int = 40
    width: int = 640
    height: int = 480
    fx: float = 380.0
    fy: float = 380.0
    distortion_model: str = "radtan"
    rate_hz: float = 20.0
    baseline_m: float = 0.12
    altitude_m: float = 2.0
    speed_mps: float = 0.35
    turbidity: float = 0.0  # beta of (M7), 1/m; 0 = clear water
    noise_sigma: float = 1.0  # grey levels
    particles: int = 0  # marine snow blobs per frame
    seed: int = 0


def _texture(rng: np.random.Generator, size: int) -> np.ndarray:
    """Multi-scale noise with a few blobs ("rocks"), 0..1 float32."""
    tex = np.zeros((size, size), np.float32)
    for sigma, amp in ((1.5, 0.35), (4.0, 0.5), (12.0, 0.8), (40.0, 1.0)):
        layer = cv2.GaussianBlur(rng.standard_normal((size, size)).astype(np.float32), (0, 0), sigma)
        tex += amp * layer / (layer.std() + 1e-9)
    for _ in range(250):
        c = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        cv2.circle(tex, c, int(rng.integers(4, 30)), float(rng.uniform(-2.5, 2.5)), -1, cv2.LINE_AA)
    tex = cv2.GaussianBlur(tex, (0, 0), 0.8)  # the camera's own blur, roughly
    tex = (tex - tex.min()) / (tex.max() - tex.min())
    return tex


def _pose(spec: PlaneSequenceSpec, t: float) -> np.ndarray:
    """T_w_b at time t: body (= camera 0 up to T_b_c0) looking down, moving along x."""
    T = np.eye(4)
    down = Rotation.from_euler("x", 180, degrees=True)  # camera z -> world -z
    wobble = Rotation.from_euler("xyz", [4 * np.sin(1.3 * t), 3 * np.sin(0.9 * t + 1), 8 * np.sin(0.5 * t)], degrees=True)
    T[:3, :3] = (wobble * down).as_matrix()
    T[:3, 3] = [spec.speed_mps * t, 0.4 * np.sin(0.6 * t), spec.altitude_m + 0.25 * np.sin(0.8 * t)]
    return T


def _rays(cam: dict) -> np.ndarray:
    """Undistorted normalised (x, y, 1) for every pixel, [H, W, 3]."""
    w, h = cam["width"], cam["height"]
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    K = np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1.0]])
    D = np.array(cam["distortion"], np.float64)
    if cam["model"] == "equidistant":
        xy = cv2.fisheye.undistortPoints(pts, K, D, criteria=_EXACT)
    else:
        xy = cv2.undistortPoints(pts, K, D if cam["model"] == "radtan" else np.zeros(4), R=np.eye(3), P=np.eye(3), criteria=_EXACT)
    xy = xy.reshape(h, w, 2)
    return np.concatenate([xy, np.ones((h, w, 1))], axis=2)


def _sensor_yaml(cam: dict) -> str:
    T = cam["T_b_c"]
    rows = ",\n         ".join(", ".join(f"{v:.12g}" for v in T[r]) for r in range(4))
    model = {"radtan": "radial-tangential", "equidistant": "equidistant", "none": "radial-tangential"}[cam["model"]]
    return (
        "%YAML:1.0\n"
        "sensor_type: camera\n"
        f"comment: synthetic plane sequence {cam['name']}\n"
        "T_BS:\n  cols: 4\n  rows: 4\n"
        f"  data: [{rows}]\n"
        f"rate_hz: {cam['rate_hz']}\n"
        f"resolution: [{cam['width']}, {cam['height']}]\n"
        "camera_model: pinhole\n"
        f"intrinsics: [{cam['fx']}, {cam['fy']}, {cam['cx']}, {cam['cy']}]\n"
        f"distortion_model: {model}\n"
        f"distortion_coefficients: [{', '.join(f'{d:.10g}' for d in cam['distortion'])}]\n"
    )


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_plane_sequence(out_dir: str | Path, spec: PlaneSequenceSpec = PlaneSequenceSpec()) -> Path:
    """Writes the sequence under out_dir/mav0 and returns out_dir."""
    out = Path(out_dir)
    rng = np.random.default_rng(spec.seed)
    tex_size, tex_res_m = 2048, 0.004  # 8.2 m x 8.2 m of seabed
    tex = _texture(rng, tex_size)
    tex_origin = np.array([-1.5, -4.1])  # world (x, y) of texel (0, 0)

    T_b_c0 = np.eye(4)
    T_b_c0[:3, 3] = [0.02, -0.06, 0.01]
    T_c0_c1 = np.eye(4)
    T_c0_c1[:3, :3] = Rotation.from_euler("xyz", [0.3, -0.5, 0.2], degrees=True).as_matrix()
    T_c0_c1[:3, 3] = [spec.baseline_m, 0.002, -0.001]
    cams = []
    for k, T_b_c in enumerate((T_b_c0, T_b_c0 @ T_c0_c1)):
        cams.append(
            dict(
                name=f"cam{k}",
                width=spec.width,
                height=spec.height,
                fx=spec.fx,
                fy=spec.fy,
                cx=(spec.width - 1) / 2 + 3.0 * k,
                cy=(spec.height - 1) / 2 - 2.0 * k,
                model=spec.distortion_model,
                distortion=DISTORTION[spec.distortion_model],
                T_b_c=T_b_c,
                rate_hz=spec.rate_hz,
            )
        )
    rays = [_rays(c) for c in cams]
    mav0 = out / "mav0"
    for c in cams:
        (mav0 / c["name"] / "data").mkdir(parents=True, exist_ok=True)
        _write_atomic(mav0 / c["name"] / "sensor.yaml", _sensor_yaml(c).encode())
    (mav0 / "cam0" / "depth").mkdir(parents=True, exist_ok=True)
    (mav0 / "state_groundtruth_estimate0").mkdir(parents=True, exist_ok=True)

    t0_ns = 1_700_000_000_000_000_000
    dt_ns = int(round(1e9 / spec.rate_hz))
    csv = ["#timestamp [ns],filename"]
    gt = [
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
        "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
        "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]"
    ]
    for i in range(spec.n_frames):
        t_ns = t0_ns + i * dt_ns
        t = i * dt_ns * 1e-9
        T_w_b = _pose(spec, t)
        v = (_pose(spec, t + 1e-3)[:3, 3] - _pose(spec, t - 1e-3)[:3, 3]) / 2e-3
        q = Rotation.from_matrix(T_w_b[:3, :3]).as_quat()  # x y z w
        gt.append(f"{t_ns}," + ",".join(f"{x:.9f}" for x in (*T_w_b[:3, 3], q[3], q[0], q[1], q[2], *v)) + ",0,0,0,0,0,0")
        particles = [(rng.uniform(0, spec.width), rng.uniform(0, spec.height), rng.uniform(1.5, 4.0)) for _ in range(spec.particles)]
        for k, c in enumerate(cams):
            T_w_c = T_w_b @ c["T_b_c"]
            R, p = T_w_c[:3, :3], T_w_c[:3, 3]
            d_w = rays[k] @ R.T  # ray directions (x, y, 1)_c in the world
            s = -p[2] / d_w[..., 2]  # plane z = 0; s = depth along the optical axis
            X = p[None, None, :] + s[..., None] * d_w
            mapx = ((X[..., 0] - tex_origin[0]) / tex_res_m).astype(np.float32)
            mapy = ((X[..., 1] - tex_origin[1]) / tex_res_m).astype(np.float32)
            J = cv2.remap(tex, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
            J = 0.15 + 0.7 * J
            dist = s * np.linalg.norm(rays[k], axis=2)  # camera-object distance for (M7)
            att = np.exp(-spec.turbidity * dist)
            img = J * att + 0.45 * (1.0 - att)  # (M7) with B = 0.45
            img = img * 255.0 + rng.normal(0.0, spec.noise_sigma, img.shape)
            for u, vv, r in particles:  # the same snow in both eyes, slightly offset
                cv2.circle(img, (int(u + 6 * k), int(vv)), int(r), 250.0, -1, cv2.LINE_AA)
            img8 = np.clip(img, 0, 255).astype(np.uint8)
            ok, png = cv2.imencode(".png", img8)
            _write_atomic(mav0 / c["name"] / "data" / f"{t_ns}.png", png.tobytes())
            if k == 0:
                depth_mm = np.where((s > 0) & np.isfinite(s), np.round(s * 1000.0), 0).clip(0, 65535)
                ok, png = cv2.imencode(".png", depth_mm.astype(np.uint16))
                _write_atomic(mav0 / "cam0" / "depth" / f"{t_ns}.png", png.tobytes())
        csv.append(f"{t_ns},{t_ns}.png")
    for c in cams:
        _write_atomic(mav0 / c["name"] / "data.csv", ("\n".join(csv) + "\n").encode())
    _write_atomic(mav0 / "state_groundtruth_estimate0" / "data.csv", ("\n".join(gt) + "\n").encode())
    return out
