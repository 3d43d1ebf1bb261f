"""Scene configs of the simulator: configs/bench/<scene>.yaml -> frozen dataclasses.

Loaded strictly by :func:`hybrid_vio.config.load_config` (unknown, missing or ill-typed keys
are ConfigErrors naming the file and key). Units in the names; colours are linear RGB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from hybrid_vio.config import load_config
from hybrid_vio.errors import ConfigError, InputError

REPO_ROOT = Path(__file__).resolve().parents[2]
BENCH_DIR = REPO_ROOT / "configs" / "bench"
RGB = tuple[float, float, float]


@dataclass(frozen=True)
class CameraIntrinsicsConfig:
    link: str  # URDF link holding the optical frame (x right, y down, z forward)
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: Literal["none", "radtan", "equidistant"]
    distortion: tuple[float, ...]

    def validate(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"width/height {self.width}x{self.height} must be >= 16 px")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"fx={self.fx}, fy={self.fy} must be > 0")


@dataclass(frozen=True)
class ImuSimConfig:
    rate_hz: float
    gyro_noise_density: float  # rad/s/sqrt(Hz)
    accel_noise_density: float  # m/s^2/sqrt(Hz)
    gyro_random_walk: float  # rad/s^2/sqrt(Hz)
    accel_random_walk: float  # m/s^3/sqrt(Hz)
    gyro_bias_sigma: float  # rad/s, spread of the turn-on bias
    accel_bias_sigma: float  # m/s^2

    def validate(self) -> None:
        if not 50.0 <= self.rate_hz <= 2000.0:
            raise ValueError(f"rate_hz {self.rate_hz} is outside [50, 2000] Hz")
        for k, v in vars(self).items():
            if v < 0:
                raise ValueError(f"{k} = {v} must be >= 0")


@dataclass(frozen=True)
class PressureSimConfig:
    rate_hz: float
    noise_pa: float
    water_density_kgpm3: float = 1025.0
    surface_pressure_pa: float = 101325.0

    def validate(self) -> None:
        if not 1.0 <= self.rate_hz <= 200.0:
            raise ValueError(f"rate_hz {self.rate_hz} is outside [1, 200] Hz")
        if self.noise_pa < 0:
            raise ValueError(f"noise_pa {self.noise_pa} must be >= 0")


@dataclass(frozen=True)
class RigSimConfig:
    urdf: str  # relative to the repository root (configs/rigs/...)
    camera_tilt_deg: float  # the URDF's camera_tilt joint: 0 forward, 90 straight down
    camera_rate_hz: float
    cameras: tuple[CameraIntrinsicsConfig, ...]
    imu: ImuSimConfig
    pressure: PressureSimConfig | None = None
    colour: bool = True  # False: grey images (AQUALOC-like)

    def validate(self) -> None:
        if not 1.0 <= self.camera_rate_hz <= 120.0:
            raise ValueError(f"camera_rate_hz {self.camera_rate_hz} is outside [1, 120] Hz")
        if not -10.0 <= self.camera_tilt_deg <= 95.0:
            raise ValueError(f"camera_tilt_deg {self.camera_tilt_deg} is outside [-10, 95]")


@dataclass(frozen=True)
class WaterConfig:
    beta_per_m: RGB  # attenuation beta_c of method.md (M7), R G B
    veil_rgb: RGB  # background (veiling) light B_c under ambient light
    surface_z_m: float  # water surface height in the world frame (z up)
    ambient_rgb: RGB  # downwelling irradiance reaching the floor (linear)
    snow_per_m3: float  # marine-snow particles per cubic metre
    scatter_albedo: float = 0.6  # fraction of the lights' attenuation that scatters back

    def validate(self) -> None:
        if min(self.beta_per_m) <= 0 or min(self.veil_rgb) < 0 or max(self.veil_rgb) > 1:
            raise ValueError(f"beta_per_m {self.beta_per_m} must be > 0 and veil_rgb {self.veil_rgb} in [0, 1]")
        if self.snow_per_m3 < 0:
            raise ValueError(f"snow_per_m3 {self.snow_per_m3} must be >= 0")


@dataclass(frozen=True)
class LightsConfig:
    intensity: float  # radiant intensity of each lamp on its axis (linear units at 1 m)
    cone_half_angle_deg: float  # beam half angle where the hot spot falls to 1/e
    colour_rgb: RGB = (1.0, 0.97, 0.9)

    def validate(self) -> None:
        if self.intensity < 0 or not 5.0 <= self.cone_half_angle_deg <= 89.0:
            raise ValueError(f"intensity {self.intensity} >= 0 and cone_half_angle_deg in [5, 89] required")


@dataclass(frozen=True)
class SeabedConfig:
    size_m: tuple[float, float]  # region x, y (the floor spans [0, x] x [0, y])
    texture: Literal["sand", "mud", "tiles", "harbour"]
    relief_m: float  # amplitude of the large-scale relief
    texel_m: float  # texture resolution
    weak_texture_fraction: float  # share of the floor covered by featureless silt
    tile_m: float = 0.3  # tiles: tile size
    walls_height_m: float = 0.0  # > 0: a tank with concrete walls of that height

    def validate(self) -> None:
        if min(self.size_m) < 2.0 or max(self.size_m) > 200.0:
            raise ValueError(f"size_m {self.size_m} must be within 2..200 m")
        if not 0.002 <= self.texel_m <= 0.05:
            raise ValueError(f"texel_m {self.texel_m} must be within 0.002..0.05 m")
        if not 0.0 <= self.weak_texture_fraction <= 1.0:
            raise ValueError(f"weak_texture_fraction {self.weak_texture_fraction} must be within 0..1")


@dataclass(frozen=True)
class AnimalsConfig:
    counts: dict[str, int]  # class name -> number of animals
    clustered: bool = True  # ranch-like patches rather than uniform
    # procedural | uodd (real UODD instances, hybrid_vio.sim.appearance): procedural by default
    # because the shipped detector finds it better (docs/simulator.md)
    appearance: str = "procedural"

    def validate(self) -> None:
        from hybrid_vio.sim.animals import CLASSES

        if self.appearance not in ("procedural", "uodd"):
            raise ValueError(f"appearance '{self.appearance}' must be procedural or uodd")
        for k, v in self.counts.items():
            if k not in CLASSES:
                raise ValueError(f"counts: unknown class '{k}' (known: {', '.join(CLASSES)})")
            if v < 0:
                raise ValueError(f"counts.{k} = {v} must be >= 0")


@dataclass(frozen=True)
class TrajectoryConfig:
    speed_mps: float
    altitude_m: float  # body height above the mean floor
    lanes: int
    lane_spacing_m: float
    margin_m: float  # distance of the survey from the region border
    revisit: bool = True  # return to the start and re-fly part of lane 1 (loop closure)
    pattern: str = "lawnmower"  # lawnmower | circuit (laps of the lanes' outline) | crosshatch (lanes, then across them) | recorded
    laps: int = 3  # circuit: laps flown (the pattern then repeats back and forth)
    fast_yaw_deg: float = 0.0  # amplitude of agile yaw swings (0: none)
    fast_yaw_period_s: float = 3.0
    heave_m: float = 0.0  # amplitude of agile heave
    heave_period_s: float = 4.0
    agile_every_s: float = 30.0  # one agile segment this often
    wobble_deg: float = 1.5  # slow roll/pitch wander of a real vehicle
    # pattern recorded: a real vehicle's path, relative to the shared data folder (docs/simulator.md)
    recorded_path: str = ""
    recorded_frame_rate_hz: float = 0.0  # > 0: first column is a frame index at this rate (AQUALOC); 0: TUM seconds

    def validate(self) -> None:
        if not 0.05 <= self.speed_mps <= 3.0:
            raise ValueError(f"speed_mps {self.speed_mps} is outside 0.05..3 m/s")
        if self.lanes < 1 or self.lane_spacing_m <= 0 or self.altitude_m <= 0.2:
            raise ValueError("lanes >= 1, lane_spacing_m > 0 and altitude_m > 0.2 required")
        if self.pattern not in ("lawnmower", "circuit", "crosshatch", "recorded"):
            raise ValueError(f"pattern '{self.pattern}' must be one of lawnmower | circuit | crosshatch | recorded")
        if (self.pattern == "recorded") != bool(self.recorded_path):
            raise ValueError("recorded_path is required by pattern recorded and used by no other pattern")
        if not (math.isfinite(self.recorded_frame_rate_hz) and self.recorded_frame_rate_hz >= 0):
            raise ValueError(f"recorded_frame_rate_hz {self.recorded_frame_rate_hz} must be >= 0")
        if self.pattern == "circuit" and (self.lanes < 2 or self.laps < 1):
            raise ValueError("a circuit needs lanes >= 2 (its outline) and laps >= 1")


@dataclass(frozen=True)
class RenderConfig:
    exposure_s: float  # shutter time (motion blur integrates over it)
    gain: float  # linear radiance -> [0, 1] sensor value
    read_noise: float  # sensor read noise, fraction of full scale
    shot_noise: float  # shot noise scale: sigma^2 = shot_noise * signal
    vignetting: float  # 0 none .. 1 strong
    blur_taps: int = 1  # > 1: motion blur samples along the exact per-pixel image motion
    gamma: float = 2.2

    def validate(self) -> None:
        if not 1e-5 <= self.exposure_s <= 0.2 or self.gain <= 0:
            raise ValueError(f"exposure_s {self.exposure_s} within 1e-5..0.2 s and gain > 0 required")
        if not 1 <= self.blur_taps <= 32:
            raise ValueError(f"blur_taps {self.blur_taps} must be within 1..32")


@dataclass(frozen=True)
class SceneConfig:
    name: str
    description: str
    duration_s: float
    short_duration_s: float
    rig: RigSimConfig
    water: WaterConfig
    lights: LightsConfig
    seabed: SeabedConfig
    animals: AnimalsConfig
    trajectory: TrajectoryConfig
    render: RenderConfig
    blackout_s: float = 0.0  # > 0: lights fail for this long, centred in the run (near-black frames)
    t0_ns: int = 1_400_000_000_000_000_000  # first stamp (EuRoC-like epoch)

    def validate(self) -> None:
        if not self.duration_s > 0 or not self.short_duration_s > 0:
            raise ValueError(f"duration_s {self.duration_s} and short_duration_s {self.short_duration_s} must be > 0")
        if self.blackout_s < 0:
            raise ValueError(f"blackout_s {self.blackout_s} must be >= 0")


def scene_names() -> list[str]:
    return sorted(p.stem for p in BENCH_DIR.glob("*.yaml"))


def load_scene(name_or_path: str) -> SceneConfig:
    """A bench scene by name (configs/bench/<name>.yaml) or by path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = BENCH_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise InputError(f"unknown scene '{name_or_path}' (known: {', '.join(scene_names())}; or pass a path to a scene .yaml)")
    elif not path.exists():
        raise InputError(f"{path}: scene file not found")
    cfg = load_config(path, SceneConfig)
    if cfg.name != path.stem:
        raise ConfigError(f"{path}: key 'name' is '{cfg.name}', expected the file's stem '{path.stem}'")
    return cfg


def resolve_repo_path(p: str) -> Path:
    path = Path(p)
    return path if path.is_absolute() else REPO_ROOT / path
