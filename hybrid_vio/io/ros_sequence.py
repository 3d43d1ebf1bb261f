"""A ROS 1 bag or MCAP file read as a Sequence, through a topic map.

The rig comes from (first that exists): the caller; the rig hybrid_vio wrote into the file
(MCAP metadata ``hybrid_vio``, or the ``/hvio/rig`` topic of a bag); camera_info plus the
topic map's ``T_b_c0`` and ``imu_noise``. Camera stamps are read from the message headers
(camera clock) and moved onto the IMU clock with the rig's offset, once, here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import yaml

from hybrid_vio.data.encoded import EncodedFrame
from hybrid_vio.data.messages import ImuSample, PressureSample
from hybrid_vio.data.rig import CameraModel, ImuModel, Rig
from hybrid_vio.data.sequence import ReadReport, Sequence
from hybrid_vio.errors import InputError
from hybrid_vio.io import ros_msgs as rm
from hybrid_vio.io.mcap_io import open_container
from hybrid_vio.io.rig_yaml import rig_from_mapping
from hybrid_vio.io.topic_map import CameraTopics, TopicMap
from hybrid_vio.trajectory import Trajectory

PRESSURE_RANGE_PA = (5.0e4, 3.0e7)  # 0.5 bar (altitude) .. 3000 m of water
DEPTH_RANGE_M = (-50.0, 11000.0)
META_NAME = "hybrid_vio"
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: the layout is ~10 kB of YAML

_ROLE_TYPES = {"imu": (rm.IMU,), "pressure": (rm.FLUID_PRESSURE,), "depth": (rm.FLUID_PRESSURE,), "groundtruth": rm.POSE_TYPES}


def embedded_layout(container) -> tuple[dict | None, dict | None]:
    """(rig mapping, topic map mapping) that hybrid_vio wrote into the file, or (None, None)."""
    text = None
    meta = container.metadata.get(META_NAME)
    if meta:
        text = meta.get("layout")
    elif "/hvio/rig" in container.topics:
        raw = next(iter(container.iter_raw("/hvio/rig")), None)
        if raw is not None:
            text = rm.Codec(container.ros_version("/hvio/rig")).decode(raw, rm.STRING, f"{container.path}: topic /hvio/rig").data
    if not text:
        return None, None
    try:
        doc = yaml.load(text, Loader=_YAML_LOADER)
    except (yaml.YAMLError, RecursionError) as exc:  # RecursionError: nesting deeper than Python's stack
        raise InputError(f"{container.path}: embedded hybrid_vio layout is not valid YAML ({exc})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{container.path}: embedded hybrid_vio layout is not a mapping")
    return doc.get("rig"), doc.get("topic_map")


def auto_topic_map(container) -> TopicMap:
    """Guesses the roles from message types: one IMU topic, one or two image topics."""
    by_type: dict[str, list[str]] = {}
    for topic, t in container.topics.items():
        by_type.setdefault(t, []).append(topic)
    listing = ", ".join(f"{k} ({v})" for k, v in sorted(container.topics.items()))
    imus = by_type.get(rm.IMU, [])
    if len(imus) != 1:
        raise InputError(
            f"{container.path}: cannot tell the IMU topic ({len(imus)} sensor_msgs/Imu topics); pass a topic map. Topics: {listing}"
        )
    images = sorted(
        by_type.get(rm.IMAGE, []) + by_type.get(rm.COMPRESSED, []), key=lambda t: (0 if "left" in t else 1 if "right" in t else 2, t)
    )
    if not 1 <= len(images) <= 2:
        raise InputError(
            f"{container.path}: cannot tell the camera topics ({len(images)} image topics); pass a topic map. Topics: {listing}"
        )
    infos = by_type.get(rm.CAMERA_INFO, [])
    cams = []
    for img in images:
        parent = img.rsplit("/", 2)[0] if img.endswith("/compressed") else img.rsplit("/", 1)[0]
        match = [i for i in infos if i.rsplit("/", 1)[0] == parent]
        cams.append(CameraTopics(image=img, camera_info=match[0] if len(match) == 1 else ""))
    fluid = by_type.get(rm.FLUID_PRESSURE, [])
    depth = [t for t in fluid if "depth" in t]
    pressure = [t for t in fluid if "depth" not in t]
    gts = [
        t
        for ty in rm.POSE_TYPES
        for t in by_type.get(ty, [])
        if any(k in t.lower() for k in ("groundtruth", "ground_truth", "mocap", "vrpn", "vicon"))
    ]
    return TopicMap(
        name="auto",
        cameras=cams,
        imu=imus[0],
        pressure=pressure[0] if len(pressure) == 1 else "",
        depth=depth[0] if len(depth) == 1 else "",
        groundtruth=gts[0] if len(gts) == 1 else "",
    )


class RosSequence(Sequence):
    def __init__(
        self, path: str | Path, topic_map: TopicMap | None = None, rig: Rig | None = None, max_imu_gap_ns: int | None = None
    ) -> None:
        self.path = Path(path)
        self.source = str(self.path)
        self.container = open_container(self.path)
        self.report = ReadReport()
        if max_imu_gap_ns is not None:
            self.max_imu_gap_ns = max_imu_gap_ns
        rig_map, tm_map = embedded_layout(self.container)
        if topic_map is None and tm_map is not None:
            from hybrid_vio.config import from_mapping

            topic_map = from_mapping(tm_map, TopicMap, source=f"{self.path} (embedded topic map)")
        self.topic_map = topic_map or auto_topic_map(self.container)
        self._check_topics()
        if rig is None and rig_map is not None:
            rig = rig_from_mapping(rig_map, f"{self.path} (embedded rig)")
        self.rig = rig or self._rig_from_camera_info()
        if len(self.rig.cameras) != len(self.topic_map.cameras):  # each camera needs its topic, and back
            raise InputError(
                f"{self.path}: the topic map lists {len(self.topic_map.cameras)} cameras, "
                f"the rig {self.rig.name} has {len(self.rig.cameras)}"
            )
        self._gt: Trajectory | None | bool = False

    # --- set-up ------------------------------------------------------------------------
    def _check_topics(self) -> None:
        tm, have = self.topic_map, self.container.topics
        listing = ", ".join(sorted(have))
        for role, topic in tm.topics().items():
            if topic not in have:
                if role == "imu" or (role.startswith("cam") and not role.endswith("_info")):
                    raise InputError(f"{self.path}: topic {topic} ({role}) is not in the file; topics in it: {listing}")
                self.report.count(f"missing optional topic {role}")
                self.report.note(f"{self.path}: optional topic {topic} ({role}) is not in the file; not used")
                tm = self._drop(tm, role)
                continue
            if role.startswith("cam"):
                allowed = (rm.CAMERA_INFO,) if role.endswith("_info") else (rm.IMAGE, rm.COMPRESSED)
            else:
                allowed = _ROLE_TYPES[role]
            if have[topic] not in allowed:
                raise InputError(f"{self.path}: topic {topic} ({role}) has type {have[topic]}, expected {' or '.join(allowed)}")
            if (role == "imu" or (role.startswith("cam") and not role.endswith("_info"))) and self.container.counts.get(topic, 1) == 0:
                raise InputError(f"{self.path}: topic {topic} ({role}) has no messages")
        self.topic_map = tm

    @staticmethod
    def _drop(tm: TopicMap, role: str) -> TopicMap:
        if role.endswith("_info"):
            k = int(role[3:-5])
            cams = list(tm.cameras)
            cams[k] = dataclasses.replace(cams[k], camera_info="")
            return dataclasses.replace(tm, cameras=cams)
        return dataclasses.replace(tm, **{role: ""})

    def _codec(self, topic: str) -> rm.Codec:
        return rm.Codec(self.container.ros_version(topic))

    def _first(self, topic: str, msgtype: str):
        raw = next(iter(self.container.iter_raw(topic)), None)
        if raw is None:
            raise InputError(f"{self.path}: topic {topic} has no messages")
        return self._codec(topic).decode(raw, msgtype, f"{self.path}: topic {topic}")

    def _rig_from_camera_info(self) -> Rig:
        tm = self.topic_map
        if not all(c.camera_info for c in tm.cameras) or not tm.T_b_c0 or tm.imu_noise is None:
            raise InputError(
                f"{self.path}: no calibration: the file holds no hybrid_vio rig and the topic map "
                f"'{tm.name}' lacks camera_info topics, T_b_c0 or imu_noise; pass Kalibr files "
                f"(--calib camchain-imucam.yaml --imu-calib imu.yaml) or a rig YAML (--rig)"
            )
        T_b_c0 = np.array(tm.T_b_c0, dtype=np.float64)
        cams = []
        for k, ct in enumerate(tm.cameras):
            topic = ct.camera_info
            info = rm.camera_info_values(self._first(topic, rm.CAMERA_INFO), self.container.ros_version(topic))
            where = f"{self.path}: topic {topic}"
            D, model = info["D"], info["distortion_model"]
            if not np.any(D):
                kind, coeffs = "none", ()
            elif model in ("plumb_bob", "rational_polynomial", "radtan"):
                if np.any(D[4:]):
                    raise InputError(f"{where}: field 'D' = {D.tolist()} has k3 or higher terms; only radtan (k1 k2 p1 p2) is supported")
                kind, coeffs = "radtan", tuple(D[:4])
            elif model in ("equidistant", "fisheye"):
                kind, coeffs = "equidistant", tuple(D[:4])
            else:
                raise InputError(f"{where}: field 'distortion_model' is '{model}', expected plumb_bob or equidistant")
            K, P = info["K"], info["P"]
            T_b_c = T_b_c0.copy()
            if k > 0:  # rectified pair: P of camera k holds -fx * baseline
                if P[0] <= 0:
                    raise InputError(f"{where}: field 'P' = {P.tolist()} gives no stereo baseline")
                T_c0_ck = np.eye(4)
                T_c0_ck[0, 3] = -P[3] / P[0]
                T_b_c = T_b_c0 @ T_c0_ck
            try:
                cams.append(
                    CameraModel(
                        name=f"cam{k}",
                        width=info["width"],
                        height=info["height"],
                        fx=K[0],
                        fy=K[4],
                        cx=K[2],
                        cy=K[5],
                        distortion_model=kind,
                        distortion=coeffs,
                        T_b_c=T_b_c,
                    )
                )
            except InputError as exc:
                raise InputError(f"{where}: {exc}") from None
        n = tm.imu_noise
        imu = ImuModel(n.gyro_noise_density, n.accel_noise_density, n.gyro_random_walk, n.accel_random_walk, n.rate_hz)
        return Rig(
            name=f"{tm.name}:{self.path.stem}", cameras=tuple(cams), imu=imu, extra={"calibration": "camera_info + topic map defaults"}
        )

    # --- streams -------------------------------------------------------------------------
    def _where(self, stream: str) -> str:
        tm = self.topic_map
        topic = {"imu": tm.imu, "pressure": tm.pressure or tm.depth}.get(stream)
        if topic is None and stream.startswith("cam"):
            topic = tm.cameras[int(stream[3:])].image
        return f"{self.path}: topic {topic}"

    def _decoded(self, topic: str) -> Iterator:
        codec, msgtype, where = self._codec(topic), self.container.topics[topic], f"{self.path}: topic {topic}"
        for raw in self.container.iter_raw(topic):
            yield codec.decode(raw, msgtype, where)

    def _read_imu(self) -> Iterator[ImuSample]:
        for msg in self._decoded(self.topic_map.imu):
            yield rm.imu_sample(msg, rm.stamp_ns(msg), self._where("imu"))

    def _read_images(self, cam_id: int) -> Iterator[EncodedFrame]:
        topic = self.topic_map.cameras[cam_id].image
        msgtype, where = self.container.topics[topic], f"{self.path}: topic {topic}"
        offset = self.rig.cameras[cam_id].time_offset_ns
        for msg in self._decoded(topic):
            yield EncodedFrame(rm.stamp_ns(msg) + offset, cam_id, rm.encoded_image(msg, msgtype, where))

    def _values(self, topic: str, scale: float, lo: float, hi: float, what: str) -> Iterator[tuple[int, float]]:
        for msg in self._decoded(topic):
            v = float(msg.fluid_pressure) * scale
            if not lo <= v <= hi:
                hint = " (set pressure_scale_to_pa in the topic map if the driver publishes mbar)" if what == "pressure" else ""
                raise InputError(
                    f"{self.path}: topic {topic} field 'fluid_pressure' = {msg.fluid_pressure} at "
                    f"{rm.stamp_ns(msg)} ns gives {what} {v:g}, outside [{lo:g}, {hi:g}]{hint}"
                )
            yield rm.stamp_ns(msg), v

    def _read_pressure(self) -> Iterator[PressureSample]:
        tm = self.topic_map
        p = self._values(tm.pressure, tm.pressure_scale_to_pa, *PRESSURE_RANGE_PA, "pressure") if tm.pressure else iter(())
        d = self._values(tm.depth, 1.0, *DEPTH_RANGE_M, "depth") if tm.depth else iter(())
        a, b = next(p, None), next(d, None)
        while a is not None or b is not None:  # pair equal stamps into one sample
            if b is None or (a is not None and a[0] < b[0]):
                yield PressureSample(a[0], pressure_pa=a[1])
                a = next(p, None)
            elif a is None or b[0] < a[0]:
                yield PressureSample(b[0], depth_m=b[1])
                b = next(d, None)
            else:
                yield PressureSample(a[0], pressure_pa=a[1], depth_m=b[1])
                a, b = next(p, None), next(d, None)

    @property
    def groundtruth(self) -> Trajectory | None:
        if self._gt is False:
            self._gt = self._read_groundtruth()
        return self._gt  # type: ignore[return-value]

    def _read_groundtruth(self) -> Trajectory | None:
        topic = self.topic_map.groundtruth
        if not topic:
            return None
        msgtype = self.container.topics[topic]
        t, p, q = [], [], []
        for msg in self._decoded(topic):
            pi, qi = rm.pose_of(msg, msgtype)
            t.append(rm.stamp_ns(msg))
            p.append(pi)
            q.append(qi)
        if not t:
            return None
        return Trajectory(
            np.array(t, dtype=np.int64),
            np.array(p),
            np.array(q),
            frame=self.topic_map.groundtruth_frame,
            source=f"{self.path}: topic {topic}",
        )
