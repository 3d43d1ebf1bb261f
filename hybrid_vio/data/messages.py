"""Sensor messages (the same fields as runtime_cpp/include/hvio/core/messages.h).

All stamps are int64 ns on the IMU clock (readers apply the camera-IMU offset once).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImuSample:
    t_ns: int
    gyro_b_radps: np.ndarray  # [3] angular rate in the body (= IMU) frame, rad/s
    accel_b_mps2: np.ndarray  # [3] specific force in the body frame, m/s^2


@dataclass(frozen=True)
class MonoFrame:
    t_ns: int
    cam_id: int
    image: np.ndarray  # uint8 [H, W] grey or [H, W, 3] BGR


@dataclass(frozen=True)
class StereoFrame:
    t_ns: int
    left: np.ndarray  # camera 0
    right: np.ndarray  # camera 1


@dataclass(frozen=True)
class PressureSample:
    t_ns: int
    pressure_pa: float | None = None  # absolute pressure, Pa
    depth_m: float | None = None  # depth below the surface, m (positive down)


Message = ImuSample | MonoFrame | StereoFrame | PressureSample
