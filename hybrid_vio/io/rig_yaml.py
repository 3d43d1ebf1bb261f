"""The rig as a configs/-style YAML (what `hvio calib import` writes and the runtime reads).

Strict both ways: ``rig_to_yaml`` writes every field, ``load_rig`` goes through
hybrid_vio.config (unknown, missing or ill-typed keys are a ConfigError naming the key).
Floats are written with repr, so a rig survives the trip exactly.

    name: aqualoc_harbor
    cameras:
      - name: cam0
        width: 640
        height: 512
        intrinsics: [fx, fy, cx, cy]       # px
        distortion_model: equidistant      # none | radtan (k1 k2 p1 p2) | equidistant (k1..k4)
        distortion: [k1, k2, k3, k4]
        T_b_c: [[...], [...], [...], [...]]  # camera pose in the body (= IMU) frame
        time_offset_ns: -40000000          # t_imu = t_cam + time_offset_ns
        rate_hz: 20.0
    imu: {gyro_noise_density, accel_noise_density, gyro_random_walk, accel_random_walk, rate_hz}
    pressure: {rate_hz, noise_pa, water_density_kgpm3, surface_pressure_pa}   # or null
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from hybrid_vio.config import from_mapping
from hybrid_vio.data.rig import CameraModel, ImuModel, PressureModel, Rig
from hybrid_vio.errors import ConfigError, InputError


@dataclass(frozen=True)
class CameraConfig:
    name: str
    width: int
    height: int
    intrinsics: tuple[float, float, float, float]
    distortion_model: Literal["none", "radtan", "equidistant"]
    distortion: list[float]
    T_b_c: list[list[float]]
    time_offset_ns: int
    rate_hz: float

    def validate(self) -> None:
        if len(self.T_b_c) != 4 or any(len(r) != 4 for r in self.T_b_c):
            raise ValueError(f"T_b_c of {self.name} must be 4 rows of 4 numbers")


@dataclass(frozen=True)
class ImuConfig:
    gyro_noise_density: float
    accel_noise_density: float
    gyro_random_walk: float
    accel_random_walk: float
    rate_hz: float


@dataclass(frozen=True)
class PressureConfig:
    rate_hz: float
    noise_pa: float
    water_density_kgpm3: float
    surface_pressure_pa: float


@dataclass(frozen=True)
class RigConfig:
    name: str
    cameras: list[CameraConfig]
    imu: ImuConfig
    pressure: PressureConfig | None = None


def rig_to_mapping(rig: Rig) -> dict:
    cams = [
        {
            "name": c.name,
            "width": c.width,
            "height": c.height,
            "intrinsics": [c.fx, c.fy, c.cx, c.cy],
            "distortion_model": c.distortion_model,
            "distortion": list(c.distortion),
            "T_b_c": [[float(v) for v in row] for row in c.T_b_c],
            "time_offset_ns": int(c.time_offset_ns),
            "rate_hz": float(c.rate_hz),
        }
        for c in rig.cameras
    ]
    i = rig.imu
    out = {
        "name": rig.name,
        "cameras": cams,
        "imu": {
            "gyro_noise_density": i.gyro_noise_density,
            "accel_noise_density": i.accel_noise_density,
            "gyro_random_walk": i.gyro_random_walk,
            "accel_random_walk": i.accel_random_walk,
            "rate_hz": i.rate_hz,
        },
        "pressure": None,
    }
    if rig.pressure is not None:
        p = rig.pressure
        out["pressure"] = {
            "rate_hz": p.rate_hz,
            "noise_pa": p.noise_pa,
            "water_density_kgpm3": p.water_density_kgpm3,
            "surface_pressure_pa": p.surface_pressure_pa,
        }
    return out


def rig_to_yaml(rig: Rig, comment: str = "") -> str:
    head = "# hybrid_vio rig (docs/datasets.md). T_b_c: camera in body (= IMU) frame; t_imu = t_cam + time_offset_ns\n"
    if comment:
        head += "".join(f"# {line}\n" for line in comment.splitlines())
    return head + yaml.dump(rig_to_mapping(rig), Dumper=_Dumper, sort_keys=False, width=120)


_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml where built in


class _Dumper(yaml.SafeDumper):
    """Block mappings, lists of numbers on one line (readable, and simple for the C++ reader)."""


def _flow_list(dumper, data):
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=all(not isinstance(v, (dict, list)) for v in data))


_Dumper.add_representer(list, _flow_list)


def rig_from_mapping(data, source: str) -> Rig:
    cfg = from_mapping(data, RigConfig, source=source)
    try:
        cams = tuple(
            CameraModel(
                name=c.name,
                width=c.width,
                height=c.height,
                fx=c.intrinsics[0],
                fy=c.intrinsics[1],
                cx=c.intrinsics[2],
                cy=c.intrinsics[3],
                distortion_model=c.distortion_model,
                distortion=tuple(c.distortion),
                T_b_c=np.array(c.T_b_c, dtype=np.float64),
                time_offset_ns=c.time_offset_ns,
                rate_hz=c.rate_hz,
            )
            for c in cfg.cameras
        )
        i = cfg.imu
        imu = ImuModel(i.gyro_noise_density, i.accel_noise_density, i.gyro_random_walk, i.accel_random_walk, i.rate_hz)
        p = cfg.pressure
        pressure = None if p is None else PressureModel(p.rate_hz, p.noise_pa, p.water_density_kgpm3, p.surface_pressure_pa)
        return Rig(name=cfg.name, cameras=cams, imu=imu, pressure=pressure)
    except InputError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def rig_from_yaml_text(text: str, source: str) -> Rig:
    try:
        data = yaml.load(text, Loader=_YAML_LOADER)
    except (yaml.YAMLError, RecursionError) as exc:  # RecursionError: nesting deeper than Python's stack
        raise ConfigError(f"{source}: not valid YAML: {exc}") from None
    return rig_from_mapping(data, source)


def load_rig(path: str | Path) -> Rig:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: rig file not readable ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: rig file is not UTF-8 text (byte {exc.start})") from None
    return rig_from_yaml_text(text, str(path))


def write_rig(rig: Rig, path: str | Path, comment: str = "") -> Path:
    """Writes the rig YAML atomically (temporary name, then os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(rig_to_yaml(rig, comment))
    os.replace(tmp, path)
    return path
