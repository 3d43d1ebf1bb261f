"""The vehicle's sensor rig from its URDF: batched forward kinematics with pytorch-kinematics.

Extrinsics live in one place, the URDF in configs/rigs/. The body frame ``b`` of the toolkit
is the IMU link; camera links are optical frames; lamp links shine along +z. The one movable
joint, ``camera_tilt``, is set by the scene (forward-looking, tilted or downward-looking).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hybrid_vio.data.rig import CameraModel, ImuModel, PressureModel, Rig
from hybrid_vio.errors import ConfigError, InputError
from hybrid_vio.sim.config import RigSimConfig, resolve_repo_path

IMU_LINK = "imu_link"
TILT_JOINT = "camera_tilt"


@dataclass(frozen=True)
class RigKinematics:
    """Link poses in the body (= IMU) frame, from one FK pass of the URDF."""

    urdf_path: Path
    T_b_link: dict[str, np.ndarray]  # link name -> [4, 4]
    camera_links: tuple[str, ...]  # cam0_optical, cam1_optical, ... in order
    light_links: tuple[str, ...]

    def T_b(self, link: str) -> np.ndarray:
        return self.T_b_link[link]


def _load_chain(path: Path):
    import pytorch_kinematics as pk

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the rig URDF ({exc.strerror})") from None
    previous = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)  # the parser builds joint offsets in the default dtype
    try:
        return pk.build_chain_from_urdf(text)
    except Exception as exc:  # the URDF parser raises assorted errors on bad XML
        raise InputError(f"{path}: not a valid URDF ({exc})") from None
    finally:
        torch.set_default_dtype(previous)


def link_poses(urdf_path: Path, joint_values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Batched FK: joint values [B] per movable joint -> {link: T_base_link [B, 4, 4]}."""
    chain = _load_chain(urdf_path)
    names = chain.get_joint_parameter_names()
    batch = max((len(np.atleast_1d(v)) for v in joint_values.values()), default=1)
    th = torch.zeros(batch, len(names), dtype=torch.float64)
    for i, n in enumerate(names):
        if n in joint_values:
            th[:, i] = torch.as_tensor(np.atleast_1d(joint_values[n]), dtype=torch.float64)
    chain = chain.to(dtype=torch.float64)
    if names:
        fk = chain.forward_kinematics(th)
    else:  # a rig without movable joints
        fk = chain.forward_kinematics(torch.zeros(batch, 0, dtype=torch.float64))
    return {k: v.get_matrix().numpy() for k, v in fk.items()}


def _clean(T: np.ndarray) -> np.ndarray:
    """pytorch-kinematics parses URDF origins in float32 (~1e-8 m / 1e-7 rad off): snap the
    translation to 0.1 um (URDF offsets are given to the mm) and re-orthonormalise R."""
    U, _, Vt = np.linalg.svd(T[:3, :3])
    out = np.eye(4)
    out[:3, :3] = U @ Vt
    out[:3, 3] = np.round(T[:3, 3], 7)
    out[np.abs(out) < 1e-9] = 0.0
    return out


def rig_kinematics(cfg: RigSimConfig) -> RigKinematics:
    path = resolve_repo_path(cfg.urdf)
    if not path.exists():
        raise ConfigError(f"rig.urdf: file '{path}' not found")
    poses = link_poses(path, {TILT_JOINT: np.array([np.deg2rad(cfg.camera_tilt_deg)])})
    if IMU_LINK not in poses:
        raise InputError(f"{path}: the URDF has no link '{IMU_LINK}' (the body frame is the IMU)")
    T_base_imu = poses[IMU_LINK][0]
    T_imu_base = np.linalg.inv(T_base_imu)
    T_b = {k: _clean(T_imu_base @ v[0]) for k, v in poses.items()}
    cams = tuple(sorted(k for k in T_b if k.startswith("cam") and k.endswith("_optical")))
    if not cams:
        raise InputError(f"{path}: the rig has no camera (no link named cam<K>_optical)")
    lights = tuple(sorted(k for k in T_b if k.startswith("light")))
    return RigKinematics(path, T_b, cams, lights)


def build_rig(name: str, cfg: RigSimConfig, kin: RigKinematics | None = None) -> Rig:
    """The toolkit's Rig (what sensor.yaml files are written from), extrinsics from the URDF."""
    kin = kin or rig_kinematics(cfg)
    by_link = {c.link: c for c in cfg.cameras}
    cams = []
    for k, link in enumerate(kin.camera_links):
        if link not in by_link:
            raise ConfigError(f"rig.cameras: no intrinsics for the URDF camera link '{link}' (configured: {', '.join(by_link) or 'none'})")
        c = by_link[link]
        cams.append(
            CameraModel(
                name=f"cam{k}",
                width=c.width,
                height=c.height,
                fx=c.fx,
                fy=c.fy,
                cx=c.cx,
                cy=c.cy,
                distortion_model=c.distortion_model,
                distortion=c.distortion,
                T_b_c=kin.T_b(link),
                rate_hz=cfg.camera_rate_hz,
            )
        )
    extra = set(by_link) - set(kin.camera_links)
    if extra:
        raise ConfigError(f"rig.cameras: links {sorted(extra)} are not cameras of {kin.urdf_path}")
    i = cfg.imu
    imu = ImuModel(i.gyro_noise_density, i.accel_noise_density, i.gyro_random_walk, i.accel_random_walk, i.rate_hz)
    p = cfg.pressure
    pressure = None if p is None else PressureModel(p.rate_hz, p.noise_pa, p.water_density_kgpm3, p.surface_pressure_pa)
    return Rig(
        name=name,
        cameras=tuple(cams),
        imu=imu,
        pressure=pressure,
        extra={"urdf": str(kin.urdf_path), "camera_tilt_deg": cfg.camera_tilt_deg},
    )


def sensor_poses(T_w_b: np.ndarray, T_b_s: np.ndarray) -> np.ndarray:
    """Batched T_w_s = T_w_b @ T_b_s for [N, 4, 4] body poses."""
    return np.einsum("nij,jk->nik", T_w_b, T_b_s)
