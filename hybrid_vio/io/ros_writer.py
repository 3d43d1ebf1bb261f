"""Writes hybrid_vio messages as ROS messages into a bag or an MCAP file, through a topic map.

Camera headers carry the camera clock (t_imu - offset), as a real recording does; the rig
and the topic map are embedded (MCAP metadata / the /hvio/rig topic) so the file reads back
to the same rig and stamps. ``write_rig=False`` makes a file exactly in a dataset's layout
(AQUALOC-like, HAUD-like) for fixtures.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import yaml

from hybrid_vio.data.encoded import EncodedFrame, EncodedImage
from hybrid_vio.data.messages import ImuSample, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.data.rig import Rig
from hybrid_vio.errors import InputError
from hybrid_vio.io import ros_msgs as rm
from hybrid_vio.io.rig_yaml import rig_to_mapping
from hybrid_vio.io.ros_sequence import META_NAME
from hybrid_vio.io.topic_map import TopicMap, default_topic_map
from hybrid_vio.trajectory import Trajectory


class RosWriter:
    def __init__(self, container, rig: Rig, topic_map: TopicMap | None = None, write_rig: bool = True, png_compression: int = 1) -> None:
        self.c = container
        self.rig = rig
        self.tm = topic_map or default_topic_map(len(rig.cameras), rig.pressure is not None, groundtruth=True)
        if len(self.tm.cameras) != len(rig.cameras):
            raise InputError(f"topic map '{self.tm.name}' has {len(self.tm.cameras)} cameras, rig {rig.name} has {len(rig.cameras)}")
        self.codec = rm.Codec(container.ros_version)
        self.png_compression = png_compression
        self._seq: dict[str, int] = {}
        self._last: dict[str, int] = {}
        self.write_rig = write_rig
        self._first_t: int | None = None

    def _put(self, topic: str, msgtype: str, msg, t_ns: int, check: bool = True) -> None:
        if self._first_t is None or t_ns < self._first_t:
            self._first_t = t_ns
        if check:
            prev = self._last.get(topic)
            if prev is not None and t_ns <= prev:
                raise InputError(f"{self.c.path}: topic {topic} stamp {t_ns} ns is not after the previous {prev} ns")
            self._last[topic] = t_ns
        self.c.write_raw(topic, msgtype, self.codec.encode(msg, msgtype), t_ns)

    def _next_seq(self, topic: str) -> int:
        s = self._seq[topic] = self._seq.get(topic, -1) + 1
        return s

    def write_imu(self, s: ImuSample) -> None:
        self._put(self.tm.imu, rm.IMU, self.codec.imu(s, self.tm.imu_frame_id, self._next_seq(self.tm.imu)), s.t_ns)

    def write_encoded(self, f: EncodedFrame) -> None:
        cam, ct = self.rig.cameras[f.cam_id], self.tm.cameras[f.cam_id]
        w, h = f.image.size()
        if (w, h) != (cam.width, cam.height):
            raise InputError(f"{self.c.path}: cam{f.cam_id} image at {f.t_ns} ns is {w}x{h}, the rig says {cam.width}x{cam.height}")
        img = f.image
        if self.tm.image_transport == "raw" and img.format != "raw":
            img = EncodedImage.from_array(img.decode(), img.source)
        elif self.tm.image_transport == "compressed" and img.format == "raw":
            img = EncodedImage(img.to_png(self.png_compression), "png", img.source)
        t_cam = f.t_ns - cam.time_offset_ns
        frame_id = ct.frame_id or cam.name
        seq = self._next_seq(ct.image)
        msgtype, msg = self.codec.image(img, t_cam, frame_id, seq)
        self._put(ct.image, msgtype, msg, t_cam)
        if ct.camera_info:
            tx = (np.linalg.inv(cam.T_b_c) @ self.rig.cameras[0].T_b_c)[0, 3] if f.cam_id else 0.0
            self._put(ct.camera_info, rm.CAMERA_INFO, self.codec.camera_info(cam, t_cam, frame_id, seq, tx), t_cam)

    def write_frame(self, frame: MonoFrame | StereoFrame) -> None:
        pairs = [(frame.cam_id, frame.image)] if isinstance(frame, MonoFrame) else [(0, frame.left), (1, frame.right)]
        for cam_id, image in pairs:
            self.write_encoded(EncodedFrame(frame.t_ns, cam_id, EncodedImage.from_array(image)))

    def write_pressure(self, s: PressureSample) -> None:
        wrote = False
        if s.pressure_pa is not None and self.tm.pressure:
            self._put(
                self.tm.pressure,
                rm.FLUID_PRESSURE,
                self.codec.fluid_pressure(
                    s.t_ns, s.pressure_pa / self.tm.pressure_scale_to_pa, "pressure", self._next_seq(self.tm.pressure)
                ),
                s.t_ns,
            )
            wrote = True
        if s.depth_m is not None and self.tm.depth:
            self._put(
                self.tm.depth,
                rm.FLUID_PRESSURE,
                self.codec.fluid_pressure(s.t_ns, s.depth_m, "pressure", self._next_seq(self.tm.depth)),
                s.t_ns,
            )
            wrote = True
        if not wrote:
            raise InputError(
                f"{self.c.path}: topic map '{self.tm.name}' has no topic for this pressure sample "
                f"at {s.t_ns} ns (pressure_pa={s.pressure_pa}, depth_m={s.depth_m})"
            )

    def write_groundtruth(self, traj: Trajectory, b_g=None, b_a=None) -> None:
        if not self.tm.groundtruth:
            raise InputError(f"{self.c.path}: topic map '{self.tm.name}' has no ground-truth topic")
        self.tm = dataclasses.replace(self.tm, groundtruth_frame=traj.frame)  # recorded in the embedded map
        for i in range(len(traj)):
            t = int(traj.t_ns[i])
            self._put(self.tm.groundtruth, rm.POSE_STAMPED, self.codec.pose_stamped(t, traj.p_w[i], traj.q_w_xyzw[i], "world", i), t)

    def _written_map(self) -> TopicMap:
        """The topic map pruned to the topics that got messages (what a reader will find)."""
        tm = self.tm
        cams = [dataclasses.replace(c, camera_info=c.camera_info if c.camera_info in self._last else "") for c in tm.cameras]
        keep = {k: (getattr(tm, k) if getattr(tm, k) in self._last else "") for k in ("pressure", "depth", "groundtruth")}
        return dataclasses.replace(tm, cameras=cams, **keep)

    def close(self) -> None:
        if self.write_rig:
            layout = yaml.safe_dump(
                {"rig": rig_to_mapping(self.rig), "topic_map": dataclasses.asdict(self._written_map())}, sort_keys=False
            )
            if self.c.has_metadata:
                self.c.add_metadata(META_NAME, {"layout": layout})
            else:  # a bag has no metadata record: the layout is a message at the first stamp
                self.c.write_raw(self.tm.rig_topic, rm.STRING, self.codec.encode(self.codec.string(layout), rm.STRING), self._first_t or 1)
        self.c.close()

    def abort(self) -> None:
        self.c.abort()

    def __enter__(self) -> RosWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def bag_writer(path, rig: Rig, topic_map: TopicMap | None = None, write_rig: bool = True, overwrite: bool = False) -> RosWriter:
    from hybrid_vio.io.rosbag1_io import Bag1Writer

    return RosWriter(Bag1Writer(path, overwrite=overwrite), rig, topic_map, write_rig)


def mcap_writer(
    path,
    rig: Rig,
    topic_map: TopicMap | None = None,
    write_rig: bool = True,
    ros_version: int = 2,
    overwrite: bool = False,
    compression: str = "zstd",
) -> RosWriter:
    from hybrid_vio.io.mcap_io import McapWriter

    return RosWriter(McapWriter(path, ros_version=ros_version, overwrite=overwrite, compression=compression), rig, topic_map, write_rig)
