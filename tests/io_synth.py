"""Small synthetic rigs, streams and dataset layouts for the I/O tests (fast: tiny images)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.data.messages import ImuSample, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.data.rig import CameraModel, ImuModel, PressureModel, Rig
from hybrid_vio.io.kalibr import camchain_yaml, imu_yaml
from hybrid_vio.trajectory import Trajectory

T0 = 1_600_000_000_000_000_000  # an epoch stamp, ns


def rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def mono_rig(offset_ns: int = -40_000_000) -> Rig:
    T = np.eye(4)
    T[:3, :3] = rot_x(90.0)  # AQUALOC's IMU is mounted sideways
    T[:3, 3] = [0.05, -0.02, 0.1]
    cam = CameraModel(
        "cam0", 64, 48, 50.5, 50.25, 32.1, 23.9, "equidistant", (-0.01, 0.002, -0.0003, 0.00004), T, time_offset_ns=offset_ns, rate_hz=20.0
    )
    return Rig("aqualoc_like", (cam,), ImuModel(1.1e-3, 2.2e-2, 3.3e-5, 4.4e-4, 200.0), PressureModel(rate_hz=10.0))


def stereo_rig(baseline_m: float = 0.12) -> Rig:
    T0c = np.array([[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0, 0, 0, 1.0]])
    T01 = np.eye(4)
    T01[0, 3] = baseline_m
    cams = tuple(
        CameraModel(f"cam{k}", 64, 40, 40.0, 40.0, 31.5, 19.5, "none", (), T, rate_hz=30.0) for k, T in enumerate((T0c, T0c @ T01))
    )
    return Rig("haud_like", cams, ImuModel(8.6e-5, 1.4e-3, 2.2e-6, 8.0e-5, 400.0))


def image(rng: np.random.Generator, cam: CameraModel) -> np.ndarray:
    return rng.integers(0, 256, (cam.height, cam.width), dtype=np.uint8)


def streams(
    rig: Rig, seconds: float = 1.0, imu_hz: float | None = None, cam_hz: float | None = None, pressure_hz: float = 10.0, seed: int = 0
):
    """(imu samples, frames, pressure samples, body ground truth) on the IMU clock."""
    rng = np.random.default_rng(seed)
    imu_hz = imu_hz or rig.imu.rate_hz
    cam_hz = cam_hz or rig.cameras[0].rate_hz
    imu = [
        ImuSample(T0 + int(i * 1e9 / imu_hz), rng.normal(0, 0.1, 3), rng.normal([0, -9.81, 0], 0.2)) for i in range(int(seconds * imu_hz))
    ]
    frames = []
    for i in range(int(seconds * cam_hz)):
        t = T0 + 3_000_000 + int(i * 1e9 / cam_hz)
        if rig.is_stereo:
            frames.append(StereoFrame(t, image(rng, rig.cameras[0]), image(rng, rig.cameras[1])))
        else:
            frames.append(MonoFrame(t, 0, image(rng, rig.cameras[0])))
    pressure = (
        [
            PressureSample(T0 + 1_000_000 + int(i * 1e9 / pressure_hz), 101325.0 + 1e4 * (1 + 0.01 * i), 1.0 + 0.01 * i)
            for i in range(int(seconds * pressure_hz))
        ]
        if rig.pressure
        else []
    )
    n = 50
    q = rng.normal(size=(n, 4))
    gt = Trajectory(
        T0 + np.arange(n, dtype=np.int64) * 20_000_000, rng.normal(size=(n, 3)), q / np.linalg.norm(q, axis=1, keepdims=True), frame="b"
    )
    return imu, frames, pressure, gt


def write_all(w, imu, frames, pressure, gt=None) -> None:
    """Writes the streams merged by time (as a recorder would), then the ground truth."""
    items = [(m.t_ns, 0, m) for m in imu] + [(m.t_ns, 1, m) for m in pressure] + [(m.t_ns, 2, m) for m in frames]
    for _, kind, m in sorted(items, key=lambda x: x[:2]):
        (w.write_imu, w.write_pressure, w.write_frame)[kind](m)
    if gt is not None:
        w.write_groundtruth(gt)


def write_kalibr(folder: Path, site: str, rig: Rig) -> tuple[Path, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    cam = folder / f"{site}_imu_camera_calib.yaml"
    cam.write_text(camchain_yaml(rig.cameras, ["/camera/image_raw"]))
    (folder / f"{site}_camera_calib.yaml").write_text("cam0: {camera_model: pinhole}\n")
    noise = folder / f"{site}_imu_noises.yaml"
    noise.write_text(imu_yaml(rig.imu, "/rtimulib_node/imu"))
    return cam, noise


def write_colmap(path: Path, indices, rng_seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(rng_seed)
    p = rng.normal(size=(len(indices), 3))
    q = rng.normal(size=(len(indices), 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as f:
        for i, pi, qi in zip(indices, p, q):
            f.write(f"{i} " + " ".join(repr(float(v)) for v in (*pi, *qi)) + "\n")
    return p, q


def write_aqualoc_raw(root: Path, site: str, number: int, rig: Rig, imu, frames, depth=None) -> Path:
    """An AQUALOC raw archive in the layout of its site (docs/datasets.md)."""
    nn = f"sequence_{number:02d}" if site == "harbor" else f"sequence_{number}"
    prefix = "harbor_" if site == "harbor" else ""
    d = root
    if site == "harbor":
        img_dir = d / f"harbor_images_{nn}"
    else:
        img_dir = d / "raw_data" / f"images_{nn}"
    img_dir.mkdir(parents=True)
    off = rig.cameras[0].time_offset_ns
    with (d / f"{prefix}img_{nn}.csv").open("w") as f:
        f.write("#timestamp [ns],filename\n")
        for k, fr in enumerate(frames):
            name = f"frame{k:06d}.png"
            cv2.imwrite(str(img_dir / name), fr.image)
            f.write(f"{fr.t_ns - off},{name}\n")
    with (d / f"{prefix}imu_{nn}.csv").open("w") as f:
        f.write("#timestamp [ns],gx,gy,gz,ax,ay,az\n")
        for s in imu:
            f.write(f"{s.t_ns}," + ",".join(repr(float(v)) for v in (*s.gyro_b_radps, *s.accel_b_mps2)) + "\n")
    if depth is not None and site == "harbor":
        with (d / f"harbor_depth_{nn}.csv").open("w") as f:
            f.write("#timestamp [ns],depth [m]\n")
            for s in depth:
                f.write(f"{s.t_ns},{s.depth_m!r}\n")
        (d / f"harbor_mag_{nn}.csv").write_text("#timestamp [ns],mx,my,mz\n")
    return d
