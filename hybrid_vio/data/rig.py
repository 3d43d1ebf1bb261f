"""The sensor rig: cameras (intrinsics, distortion, T_b_c, time offset), IMU noise, pressure.

Plain validated values; calibration import (Kalibr, EuRoC sensor.yaml) and export to the
runtime's config live in hybrid_vio.io.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hybrid_vio.errors import InputError

DistortionModel = Literal["none", "radtan", "equidistant"]
_N_COEFFS = {"none": 0, "radtan": 4, "equidistant": 4}  # radtan: k1 k2 p1 p2; equidistant: k1..k4


@dataclass(frozen=True)
class CameraModel:
    name: str  # "cam0"
    width: int  # px
    height: int  # px
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: DistortionModel
    distortion: tuple[float, ...]
    T_b_c: np.ndarray  # [4, 4] camera pose in the body (= IMU) frame
    time_offset_ns: int = 0  # t_imu = t_cam + time_offset_ns
    rate_hz: float = 20.0

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise InputError(f"camera {self.name}: resolution {self.width}x{self.height} is not positive")
        if not (self.fx > 0 and self.fy > 0):
            raise InputError(f"camera {self.name}: focal lengths fx={self.fx}, fy={self.fy} must be > 0")
        values = {
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "rate_hz": self.rate_hz,
            **{f"distortion[{k}]": d for k, d in enumerate(self.distortion)},
        }
        bad = {k: v for k, v in values.items() if not np.isfinite(v)}
        if bad:  # a NaN would pass every comparison below and reach the estimator
            raise InputError(f"camera {self.name}: {', '.join(f'{k}={v}' for k, v in bad.items())} not finite")
        if self.distortion_model not in _N_COEFFS:
            raise InputError(f"camera {self.name}: distortion model '{self.distortion_model}' is not one of {sorted(_N_COEFFS)}")
        if len(self.distortion) != _N_COEFFS[self.distortion_model]:
            raise InputError(
                f"camera {self.name}: {self.distortion_model} needs {_N_COEFFS[self.distortion_model]} "
                f"coefficients, got {len(self.distortion)}"
            )
        T = np.asarray(self.T_b_c, dtype=np.float64)
        if (
            T.shape != (4, 4)
            or not np.isfinite(T).all()
            or not np.allclose(T[3], [0, 0, 0, 1])
            or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6)
        ):
            raise InputError(f"camera {self.name}: T_b_c is not a rigid 4x4 transform")
        object.__setattr__(self, "T_b_c", T)
        object.__setattr__(self, "distortion", tuple(float(d) for d in self.distortion))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class ImuModel:
    gyro_noise_density: float  # rad/s/sqrt(Hz)
    accel_noise_density: float  # m/s^2/sqrt(Hz)
    gyro_random_walk: float  # rad/s^2/sqrt(Hz)
    accel_random_walk: float  # m/s^3/sqrt(Hz)
    rate_hz: float = 200.0

    def __post_init__(self) -> None:
        for name in ("gyro_noise_density", "accel_noise_density", "gyro_random_walk", "accel_random_walk", "rate_hz"):
            value = getattr(self, name)
            if not (value >= 0 and np.isfinite(value)):
                raise InputError(f"imu: {name} = {value} must be a finite number >= 0")


@dataclass(frozen=True)
class PressureModel:
    rate_hz: float = 10.0
    noise_pa: float = 50.0  # white noise, Pa (about 5 mm of sea water)
    water_density_kgpm3: float = 1025.0
    surface_pressure_pa: float = 101325.0

    def __post_init__(self) -> None:
        for name in ("rate_hz", "noise_pa", "water_density_kgpm3", "surface_pressure_pa"):
            value = getattr(self, name)
            if not (value >= 0 and np.isfinite(value)):
                raise InputError(f"pressure: {name} = {value} must be a finite number >= 0")


@dataclass(frozen=True)
class Rig:
    name: str
    cameras: tuple[CameraModel, ...]
    imu: ImuModel
    pressure: PressureModel | None = None
    extra: dict = field(default_factory=dict)  # reader-specific facts kept for the record

    def __post_init__(self) -> None:
        if not self.cameras:
            raise InputError(f"rig {self.name}: has no cameras")
        object.__setattr__(self, "cameras", tuple(self.cameras))

    @property
    def is_stereo(self) -> bool:
        return len(self.cameras) >= 2

    def T_c0_c1(self) -> np.ndarray:
        """Right camera in the left camera's frame (stereo extrinsics)."""
        if not self.is_stereo:
            raise InputError(f"rig {self.name}: not a stereo rig")
        return np.linalg.inv(self.cameras[0].T_b_c) @ self.cameras[1].T_b_c
