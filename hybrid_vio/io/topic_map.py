"""Which topic carries what, for ROS 1 bags and MCAP files (configs/datasets/*.yaml).

Loaded strictly through hybrid_vio.config: an unknown or misspelt key is a ConfigError.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Literal

from hybrid_vio.config import load_config
from hybrid_vio.errors import ConfigError

DATASETS_DIR = Path(__file__).resolve().parents[2] / "configs" / "datasets"


@dataclass(frozen=True)
class CameraTopics:
    image: str  # sensor_msgs/Image or sensor_msgs/CompressedImage
    camera_info: str = ""  # sensor_msgs/CameraInfo ("" = none)
    frame_id: str = ""  # written into headers by the writers


@dataclass(frozen=True)
class ImuNoiseFallback:
    """Used only when neither the file nor a calibration file gives the IMU noise."""

    gyro_noise_density: float
    accel_noise_density: float
    gyro_random_walk: float
    accel_random_walk: float
    rate_hz: float


@dataclass(frozen=True)
class TopicMap:
    name: str
    cameras: list[CameraTopics]
    imu: str  # sensor_msgs/Imu
    pressure: str = ""  # sensor_msgs/FluidPressure, absolute pressure
    depth: str = ""  # sensor_msgs/FluidPressure whose fluid_pressure field holds depth in m (AQUALOC)
    groundtruth: str = ""  # geometry_msgs/PoseStamped, TransformStamped or nav_msgs/Odometry
    groundtruth_frame: Literal["b", "c0"] = "b"  # the frame whose pose the ground truth gives
    pressure_scale_to_pa: float = 1.0  # 100.0 for a driver that publishes mbar
    image_transport: Literal["raw", "compressed"] = "raw"  # how the writers store images
    imu_frame_id: str = "imu"
    rig_topic: str = "/hvio/rig"  # std_msgs/String with the rig YAML (written by hybrid_vio)
    # Without calibration files and without a rig topic, the rig is built from camera_info
    # plus these (a rectified stereo pair: T_c0_c1 from the right projection matrix).
    T_b_c0: list[list[float]] = field(default_factory=list)
    imu_noise: ImuNoiseFallback | None = None

    def validate(self) -> None:
        if not self.cameras:
            raise ValueError("cameras must list at least one camera")
        if self.T_b_c0 and (len(self.T_b_c0) != 4 or any(len(r) != 4 for r in self.T_b_c0)):
            raise ValueError("T_b_c0 must be 4 rows of 4 numbers")
        if not self.pressure_scale_to_pa > 0:
            raise ValueError(f"pressure_scale_to_pa must be > 0, got {self.pressure_scale_to_pa}")

    def topics(self) -> dict[str, str]:
        """role -> topic for every topic in use."""
        out = {f"cam{k}": c.image for k, c in enumerate(self.cameras)}
        out.update({f"cam{k}_info": c.camera_info for k, c in enumerate(self.cameras) if c.camera_info})
        out.update(
            {
                k: v
                for k, v in (("imu", self.imu), ("pressure", self.pressure), ("depth", self.depth), ("groundtruth", self.groundtruth))
                if v
            }
        )
        return out


def load_topic_map(path_or_name: str | Path) -> TopicMap:
    """A YAML path, or the name of a file in configs/datasets/ ('haud', 'aqualoc', 'hvio')."""
    p = Path(path_or_name)
    if not p.suffix and not p.exists():
        p = DATASETS_DIR / f"{path_or_name}.yaml"
    try:
        return load_config(p, TopicMap)
    except UnicodeDecodeError as exc:  # the loader reads the file as UTF-8 text
        raise ConfigError(f"{p}: topic map is not UTF-8 text ({exc.reason} at byte {exc.start})") from None


@lru_cache(maxsize=8)
def builtin_topic_map(name: str) -> TopicMap:
    """A map of configs/datasets/ by name, parsed once per process (the files ship with the
    package; detecting a bag's layout would otherwise parse one per file opened)."""
    return load_topic_map(DATASETS_DIR / f"{name}.yaml")


def default_topic_map(n_cameras: int, pressure: bool, groundtruth: bool) -> TopicMap:
    """The layout hybrid_vio writes into MCAP and bags of its own."""
    cams = [CameraTopics(image=f"/cam{k}/image", camera_info=f"/cam{k}/camera_info", frame_id=f"cam{k}") for k in range(n_cameras)]
    return TopicMap(
        name="hvio",
        cameras=cams,
        imu="/imu0",
        pressure="/pressure0" if pressure else "",
        depth="/depth0" if pressure else "",
        groundtruth="/groundtruth/pose" if groundtruth else "",
        groundtruth_frame="b",
        image_transport="compressed",
    )
