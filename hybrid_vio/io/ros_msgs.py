"""ROS message <-> hybrid_vio message conversion, for ROS 1 (bag, ROS 1-in-MCAP) and ROS 2 (CDR).

One codec for every container: rosbags' typestores (Noetic for ROS 1, Humble for ROS 2)
serialise and deserialise; containers (rosbag1_io, mcap_io) only move bytes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hybrid_vio.data.encoded import EncodedImage
from hybrid_vio.data.messages import ImuSample
from hybrid_vio.data.rig import CameraModel
from hybrid_vio.errors import InputError

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMU = "sensor_msgs/msg/Imu"
FLUID_PRESSURE = "sensor_msgs/msg/FluidPressure"
MAGNETIC = "sensor_msgs/msg/MagneticField"
TEMPERATURE = "sensor_msgs/msg/Temperature"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
STRING = "std_msgs/msg/String"
POSE_TYPES = (POSE_STAMPED, TRANSFORM_STAMPED, ODOMETRY)


def normalize_type(name: str) -> str:
    """'sensor_msgs/Image' (ROS 1) -> 'sensor_msgs/msg/Image' (the form used here)."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


@lru_cache(maxsize=2)
def typestore(ros_version: int):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)


@dataclass(frozen=True)
class Codec:
    ros_version: int  # 1: ROS 1 serialisation, 2: CDR

    @property
    def ts(self):
        return typestore(self.ros_version)

    def decode(self, raw: bytes | memoryview, msgtype: str, where: str):
        try:
            if self.ros_version == 1:
                return self.ts.deserialize_ros1(raw, msgtype)
            return self.ts.deserialize_cdr(raw, msgtype)
        except Exception as exc:  # rosbags raises struct.error, IndexError, ... on bad bytes
            raise InputError(f"{where}: {msgtype} message does not decode ({type(exc).__name__}: {exc})") from None

    def encode(self, msg, msgtype: str) -> bytes:
        if self.ros_version == 1:
            return bytes(self.ts.serialize_ros1(msg, msgtype))
        return bytes(self.ts.serialize_cdr(msg, msgtype))

    def msgdef(self, msgtype: str) -> str:
        return self.ts.generate_msgdef(msgtype, ros_version=self.ros_version)[0]

    def schema_name(self, msgtype: str) -> str:
        return msgtype.replace("/msg/", "/") if self.ros_version == 1 else msgtype

    # --- builders ---------------------------------------------------------------------
    def header(self, t_ns: int, frame_id: str, seq: int = 0):
        T = self.ts.types
        stamp = T["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))
        if self.ros_version == 1:
            return T["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def imu(self, s: ImuSample, frame_id: str, seq: int = 0):
        T = self.ts.types
        v3, q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
        cov = np.zeros(9)
        orient_cov = cov.copy()
        orient_cov[0] = -1.0  # REP 145: no orientation estimate
        g, a = s.gyro_b_radps, s.accel_b_mps2
        return T[IMU](
            header=self.header(s.t_ns, frame_id, seq),
            orientation=q(x=0.0, y=0.0, z=0.0, w=0.0),
            orientation_covariance=orient_cov,
            angular_velocity=v3(x=float(g[0]), y=float(g[1]), z=float(g[2])),
            angular_velocity_covariance=cov,
            linear_acceleration=v3(x=float(a[0]), y=float(a[1]), z=float(a[2])),
            linear_acceleration_covariance=cov.copy(),
        )

    def image(self, img: EncodedImage, t_ns: int, frame_id: str, seq: int = 0):
        """(msgtype, message): PNG/JPEG as CompressedImage with the bytes unchanged, raw as Image."""
        T = self.ts.types
        data = np.frombuffer(img.data, dtype=np.uint8)
        if img.format == "raw":
            return IMAGE, T[IMAGE](
                header=self.header(t_ns, frame_id, seq),
                height=img.height,
                width=img.width,
                encoding=img.encoding,
                is_bigendian=0,
                step=img.step,
                data=data,
            )
        return COMPRESSED, T[COMPRESSED](header=self.header(t_ns, frame_id, seq), format=img.format, data=data)

    def camera_info(self, cam: CameraModel, t_ns: int, frame_id: str, seq: int = 0, tx_m: float = 0.0):
        """``tx_m``: x of the left camera's origin in this camera (ROS stereo: P[3] = fx * tx_m)."""
        T = self.ts.types
        K = cam.K.reshape(-1)
        P = np.zeros(12)
        P[[0, 2, 3, 5, 6, 10]] = [cam.fx, cam.cx, cam.fx * tx_m, cam.fy, cam.cy, 1.0]
        model = {"radtan": "plumb_bob", "equidistant": "equidistant", "none": "plumb_bob"}[cam.distortion_model]
        D = np.array(cam.distortion + ((0.0,) if model == "plumb_bob" else ()), dtype=np.float64)
        if cam.distortion_model == "none":
            D = np.zeros(5)
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        names = ("D", "K", "R", "P") if self.ros_version == 1 else ("d", "k", "r", "p")
        fields = dict(zip(names, (D, K, np.eye(3).reshape(-1), P)))
        return T[CAMERA_INFO](
            header=self.header(t_ns, frame_id, seq),
            height=cam.height,
            width=cam.width,
            distortion_model=model,
            binning_x=0,
            binning_y=0,
            roi=roi,
            **fields,
        )

    def fluid_pressure(self, t_ns: int, value: float, frame_id: str, seq: int = 0):
        return self.ts.types[FLUID_PRESSURE](header=self.header(t_ns, frame_id, seq), fluid_pressure=float(value), variance=0.0)

    def pose_stamped(self, t_ns: int, p, q_xyzw, frame_id: str, seq: int = 0):
        T = self.ts.types
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=T["geometry_msgs/msg/Quaternion"](x=float(q_xyzw[0]), y=float(q_xyzw[1]), z=float(q_xyzw[2]), w=float(q_xyzw[3])),
        )
        return T[POSE_STAMPED](header=self.header(t_ns, frame_id, seq), pose=pose)

    def string(self, text: str):
        return self.ts.types[STRING](data=text)


# --- parsers -----------------------------------------------------------------------------


def stamp_ns(msg) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def header_stamp_ns(raw: bytes | memoryview, ros_version: int, where: str = "message") -> int:
    """The header stamp straight from the serialised bytes (counting images needs no decode)."""
    try:
        if ros_version == 1:  # uint32 seq, uint32 sec, uint32 nsec
            sec, nsec = struct.unpack_from("<II", raw, 4)
        else:  # 4-byte CDR encapsulation, then int32 sec, uint32 nanosec (little endian: 0x0001)
            fmt = "<iI" if bytes(raw[1:2]) == b"\x01" else ">iI"
            sec, nsec = struct.unpack_from(fmt, raw, 4)
    except struct.error:
        raise InputError(f"{where}: message of {len(raw)} bytes is too short to hold a header stamp") from None
    return sec * 1_000_000_000 + nsec


def imu_sample(msg, t_ns: int, where: str = "sensor_msgs/Imu") -> ImuSample:
    g, a = msg.angular_velocity, msg.linear_acceleration
    gyro = np.array([g.x, g.y, g.z], dtype=np.float64)
    accel = np.array([a.x, a.y, a.z], dtype=np.float64)
    if not (np.isfinite(gyro).all() and np.isfinite(accel).all()):
        field = "angular_velocity" if not np.isfinite(gyro).all() else "linear_acceleration"
        raise InputError(
            f"{where}: field '{field}' at {t_ns} ns is not finite ({(gyro if field == 'angular_velocity' else accel).tolist()})"
        )
    return ImuSample(t_ns, gyro, accel)


def encoded_image(msg, msgtype: str, where: str) -> EncodedImage:
    data = bytes(msg.data)
    if not data:
        raise InputError(f"{where}: image at {stamp_ns(msg)} ns is empty (0 bytes)")
    if msgtype == IMAGE:
        if msg.width == 0 or msg.height == 0:
            raise InputError(f"{where}: image at {stamp_ns(msg)} ns has size {msg.width}x{msg.height}")
        return EncodedImage(data, "raw", where, int(msg.width), int(msg.height), str(msg.encoding), int(msg.step))
    fmt = str(msg.format).lower()
    if "png" in fmt:
        kind = "png"
    elif "jpeg" in fmt or "jpg" in fmt:
        kind = "jpeg"
    else:
        raise InputError(f"{where}: CompressedImage format '{msg.format}' is neither png nor jpeg")
    return EncodedImage(data, kind, where)


def pose_of(msg, msgtype: str) -> tuple[np.ndarray, np.ndarray]:
    """(p [3], q_xyzw [4]) of a PoseStamped, TransformStamped or Odometry."""
    if msgtype == TRANSFORM_STAMPED:
        t, r = msg.transform.translation, msg.transform.rotation
        return np.array([t.x, t.y, t.z]), np.array([r.x, r.y, r.z, r.w])
    pose = msg.pose.pose if msgtype == ODOMETRY else msg.pose
    return (
        np.array([pose.position.x, pose.position.y, pose.position.z]),
        np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w]),
    )


def camera_info_values(msg, ros_version: int) -> dict:
    K = np.asarray(msg.K if ros_version == 1 else msg.k, dtype=np.float64)
    D = np.asarray(msg.D if ros_version == 1 else msg.d, dtype=np.float64)
    P = np.asarray(msg.P if ros_version == 1 else msg.p, dtype=np.float64)
    return {"width": int(msg.width), "height": int(msg.height), "K": K, "D": D, "P": P, "distortion_model": str(msg.distortion_model)}
