"""Kalibr calibration files -> Rig parts (and back, for fixtures and exchange).

camchain / camchain-imucam YAML (Kalibr wiki "yaml formats")::

    cam0:
      camera_model: pinhole
      intrinsics: [fu, fv, pu, pv]
      distortion_model: radtan | equidistant | none
      distortion_coeffs: [...]
      resolution: [width, height]
      T_cam_imu: 4x4 (imu -> cam)          # camchain-imucam only
      timeshift_cam_imu: -0.04             # s, t_imu = t_cam + shift
      T_cn_cnm1: 4x4 (cam n-1 -> cam n)    # cam1.. of a stereo camchain
      rostopic: /camera/image_raw

imu YAML: accelerometer_noise_density, accelerometer_random_walk, gyroscope_noise_density,
gyroscope_random_walk, update_rate, rostopic (at top level, or under ``imu0:``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from hybrid_vio.conventions import s_to_ns
from hybrid_vio.data.rig import CameraModel, ImuModel
from hybrid_vio.errors import InputError
from hybrid_vio.io.fields import matrix4, naming, number, numbers, read_text

_MODELS = {"radtan": "radtan", "equidistant": "equidistant", "none": "none"}


_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml where built in


def _load(path: Path) -> dict:
    text = read_text(path, "calibration file")
    try:
        data = yaml.load(text, Loader=_YAML_LOADER)
    except (yaml.YAMLError, RecursionError) as exc:  # RecursionError: nesting deeper than Python's stack
        raise InputError(f"{path}: not valid YAML ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping of Kalibr fields")
    return data


def _get(d: dict, key: str, path: Path, where: str):
    if key not in d:
        raise InputError(f"{path}: field '{where}.{key}' is missing")
    return d[key]


def _inverse(T: np.ndarray, path: Path, where: str) -> np.ndarray:
    try:
        return np.linalg.inv(T)
    except np.linalg.LinAlgError:
        raise InputError(f"{path}: field '{where}' is singular, not a rigid transform ({T.tolist()})") from None


def read_camchain(path: str | Path, rate_hz: float = 20.0, require_imu: bool = True) -> tuple[CameraModel, ...]:
    """Cameras of a Kalibr camchain(-imucam); ``require_imu`` demands cam0's T_cam_imu."""
    path = Path(path)
    d = _load(path)
    names = sorted((k for k in d if isinstance(k, str) and k.startswith("cam") and k[3:].isdigit()), key=lambda k: int(k[3:]))
    if not names or names[0] != "cam0":
        raise InputError(f"{path}: no 'cam0' entry (keys: {sorted(map(str, d))})")
    cams: list[CameraModel] = []
    for n in names:
        c = d[n]
        if not isinstance(c, dict):
            raise InputError(f"{path}: field '{n}' is not a mapping")
        with naming(path):
            cams.append(_camera(c, n, path, cams[-1] if cams else None, rate_hz, require_imu))
    return tuple(cams)


def _camera(c: dict, n: str, path: Path, previous: CameraModel | None, rate_hz: float, require_imu: bool) -> CameraModel:
    """One camN entry of a camchain; ``previous`` is cam(N-1) (for T_cn_cnm1)."""
    model = str(c.get("camera_model", "pinhole"))
    if model != "pinhole":
        raise InputError(f"{path}: field '{n}.camera_model' is '{model}', only 'pinhole' is supported")
    dist = str(_get(c, "distortion_model", path, n))
    if dist not in _MODELS:
        raise InputError(f"{path}: field '{n}.distortion_model' is '{dist}', expected one of {sorted(_MODELS)}")
    fu, fv, pu, pv = numbers(_get(c, "intrinsics", path, n), str(path), f"{n}.intrinsics", 4)
    width, height = numbers(_get(c, "resolution", path, n), str(path), f"{n}.resolution", 2, integer=True)
    if "T_cam_imu" in c:
        T_c_b = matrix4(c["T_cam_imu"], str(path), f"{n}.T_cam_imu")
    elif previous is not None and "T_cn_cnm1" in c:
        T_c_b = matrix4(c["T_cn_cnm1"], str(path), f"{n}.T_cn_cnm1") @ np.linalg.inv(previous.T_b_c)
    elif not require_imu and n == "cam0":
        T_c_b = np.eye(4)
    else:
        raise InputError(f"{path}: field '{n}.T_cam_imu' is missing (a camchain-imucam file is needed)")
    shift = number(c.get("timeshift_cam_imu", 0.0), str(path), f"{n}.timeshift_cam_imu")
    if abs(shift) > 1.0:
        raise InputError(f"{path}: field '{n}.timeshift_cam_imu' is {shift} s; expected seconds below 1")
    distortion = numbers(c.get("distortion_coeffs", []), str(path), f"{n}.distortion_coeffs")
    return CameraModel(
        name=n,
        width=width,
        height=height,
        fx=fu,
        fy=fv,
        cx=pu,
        cy=pv,
        distortion_model=_MODELS[dist],
        distortion=tuple(distortion),  # type: ignore[arg-type]
        T_b_c=_inverse(T_c_b, path, f"{n}.T_cam_imu"),
        time_offset_ns=int(s_to_ns(shift)),
        rate_hz=rate_hz,
    )


def read_imu_yaml(path: str | Path) -> ImuModel:
    path = Path(path)
    d = _load(path)
    where = "imu0" if isinstance(d.get("imu0"), dict) else ""
    d = d["imu0"] if where else d

    def num(key: str, default: float | None = None) -> float:
        v = d.get(key, default)
        if v is None:
            raise InputError(f"{path}: field '{(where + '.') if where else ''}{key}' is missing")
        return number(v, str(path), f"{(where + '.') if where else ''}{key}", minimum=0.0)

    return ImuModel(
        gyro_noise_density=num("gyroscope_noise_density"),
        accel_noise_density=num("accelerometer_noise_density"),
        gyro_random_walk=num("gyroscope_random_walk"),
        accel_random_walk=num("accelerometer_random_walk"),
        rate_hz=num("update_rate", 200.0),
    )


def camchain_yaml(cameras, topics: list[str] | None = None) -> str:
    out = {}
    for k, c in enumerate(cameras):
        e = {
            "camera_model": "pinhole",
            "intrinsics": [c.fx, c.fy, c.cx, c.cy],
            "distortion_model": c.distortion_model,
            "distortion_coeffs": list(c.distortion),
            "resolution": [c.width, c.height],
            "T_cam_imu": np.linalg.inv(c.T_b_c).tolist(),
            "timeshift_cam_imu": c.time_offset_ns * 1e-9,
        }
        if k:
            e["T_cn_cnm1"] = (np.linalg.inv(c.T_b_c) @ cameras[k - 1].T_b_c).tolist()
        if topics and k < len(topics):
            e["rostopic"] = topics[k]
        out[f"cam{k}"] = e
    return yaml.safe_dump(out, sort_keys=False, default_flow_style=None)


def imu_yaml(imu: ImuModel, topic: str = "/imu0") -> str:
    return yaml.safe_dump(
        {
            "accelerometer_noise_density": imu.accel_noise_density,
            "accelerometer_random_walk": imu.accel_random_walk,
            "gyroscope_noise_density": imu.gyro_noise_density,
            "gyroscope_random_walk": imu.gyro_random_walk,
            "rostopic": topic,
            "update_rate": imu.rate_hz,
        },
        sort_keys=False,
    )
