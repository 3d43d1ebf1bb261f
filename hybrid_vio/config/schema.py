"""Config schemas. Field names equal YAML keys; units in names (docs/conventions.md).

``RuntimeConfig`` mirrors the C++ ``hvio::RuntimeOptions`` (runtime_cpp/include/hvio/
runtime_options.h): both loaders read the same configs/runtime/*.yaml, and a test checks
that they agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class ImuNoiseConfig:
    gyro_noise_density: float  # rad/s/sqrt(Hz)
    accel_noise_density: float  # m/s^2/sqrt(Hz)
    gyro_random_walk: float  # rad/s^2/sqrt(Hz)
    accel_random_walk: float  # m/s^3/sqrt(Hz)
    integration_sigma: float  # m/s^2
    gravity_mps2: float

    def validate(self) -> None:
        for name, value in vars(self).items():
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")


@dataclass(frozen=True)
class SmootherConfig:
    lag_s: float

    def validate(self) -> None:
        if not self.lag_s > 0:
            raise ValueError(f"lag_s must be > 0, got {self.lag_s}")


@dataclass(frozen=True)
class EstimatorConfig:
    """runtime_cpp/include/hvio/backend/estimator_options.h says what each field does."""

    keyframe_interval_s: float
    min_keyframe_interval_s: float
    relinearize_skip: int
    relinearize_threshold: float
    solver_iterations: int
    factorization: Literal["cholesky", "qr"]
    pixel_sigma_px: float
    use_huber: bool
    huber_k: float
    weight_mode: Literal["uniform", "handmade", "learned"]
    min_weight: float
    min_track_observations: int
    min_depth_m: float
    max_depth_m: float
    max_reprojection_px: float
    min_features: int
    landmark_prior_sigma_m: float
    init_velocity_sigma_mps: float
    init_accel_bias_sigma: float
    init_gyro_bias_sigma: float
    init_imu_window_s: float
    mono_init_window_s: float
    estimate_extrinsic: bool
    extrinsic_rotation_sigma_rad: float
    extrinsic_translation_sigma_m: float
    use_depth: bool
    depth_sigma_m: float
    max_speed_mps: float
    max_imu_gap_s: float

    def validate(self) -> None:
        for name in ("keyframe_interval_s", "relinearize_threshold", "pixel_sigma_px", "huber_k", "min_weight", "depth_sigma_m", "landmark_prior_sigma_m", "max_speed_mps",
                     "extrinsic_rotation_sigma_rad", "extrinsic_translation_sigma_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.mono_init_window_s <= 30.0:
            raise ValueError(f"mono_init_window_s must be within 0..30 s, got {self.mono_init_window_s}")
        if self.solver_iterations < 1:
            raise ValueError(f"solver_iterations must be >= 1, got {self.solver_iterations}")
        if not 0.0 <= self.min_keyframe_interval_s <= self.keyframe_interval_s:
            raise ValueError(f"min_keyframe_interval_s must be within 0..keyframe_interval_s "
                             f"({self.keyframe_interval_s}), got {self.min_keyframe_interval_s}")


@dataclass(frozen=True)
class InferenceConfig:
    onnx_library: str  # empty: $HVIO_ORT_LIBRARY, else the onnxruntime wheel's library
    intra_op_threads: int

    def validate(self) -> None:
        if self.intra_op_threads < 1:
            raise ValueError(f"intra_op_threads must be >= 1, got {self.intra_op_threads}")


@dataclass(frozen=True)
class RuntimeConfig:
    name: str
    imu: ImuNoiseConfig
    smoother: SmootherConfig
    # The front-end's ~50 options are read and validated by the C++ runtime alone
    # (FrontendOptions::fromYaml; `hvio check-config` runs it); Python only carries them.
    frontend: dict
    estimator: EstimatorConfig
    inference: InferenceConfig

    def validate(self) -> None:
        if self.smoother.lag_s < 2 * self.estimator.keyframe_interval_s:
            raise ValueError(f"smoother.lag_s ({self.smoother.lag_s} s) must hold at least two "
                             "estimator.keyframe_interval_s")
