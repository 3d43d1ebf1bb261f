"""Conversion between formats: a Sequence streamed into a writer, all or nothing.

Images stay encoded on the way (PNG bytes are copied, raw pixels become PNG for ASL), so
ASL -> MCAP -> ASL gives back the same files. The writers build the output under a
temporary name and rename it at the end; any error (or Ctrl-C) removes it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.data.encoded import EncodedFrame
from hybrid_vio.data.messages import ImuSample, PressureSample
from hybrid_vio.data.rig import PressureModel
from hybrid_vio.data.sequence import Sequence
from hybrid_vio.errors import InputError, OutputError
from hybrid_vio.io.topic_map import TopicMap
from hybrid_vio.trajectory import Trajectory

TARGETS = ("asl", "mcap", "bag")


@dataclass
class ConvertStats:
    messages: int = 0
    imu: int = 0
    images: int = 0
    pressure: int = 0
    groundtruth_poses: int = 0
    image_bytes: int = 0
    seconds: float = 0.0
    skipped: int = 0


def make_writer(
    to: str,
    dst: Path,
    seq: Sequence,
    overwrite: bool = False,
    topic_map: TopicMap | None = None,
    ros_version: int = 2,
    embed_rig: bool = True,
):
    rig = seq.rig
    if to == "asl":
        from hybrid_vio.io.asl import AslWriter

        if rig.pressure is None and _has_pressure(seq):
            rig = type(rig)(rig.name, rig.cameras, rig.imu, PressureModel(), rig.extra)
        return AslWriter(dst, rig, overwrite=overwrite)
    from hybrid_vio.io.ros_writer import bag_writer, mcap_writer

    if to == "mcap":
        return mcap_writer(dst, rig, topic_map, embed_rig, ros_version=ros_version, overwrite=overwrite)
    if to == "bag":
        return bag_writer(dst, rig, topic_map, embed_rig, overwrite=overwrite)
    raise InputError(f"--to '{to}' is not one of {', '.join(TARGETS)}")


def _has_pressure(seq: Sequence) -> bool:
    return next(iter(seq.iter_pressure()), None) is not None


def body_trajectory(traj: Trajectory, seq: Sequence) -> Trajectory:
    """Ground truth of the camera (AQUALOC's COLMAP) re-expressed as T_w_b = T_w_c0 * T_c0_b."""
    if traj.frame == "b":
        return traj
    from scipy.spatial.transform import Rotation

    T = traj.matrices() @ np.linalg.inv(seq.rig.cameras[0].T_b_c)
    return Trajectory(traj.t_ns, T[:, :3, 3], Rotation.from_matrix(T[:, :3, :3]).as_quat(), frame="b", source=traj.source)


def convert(
    seq: Sequence,
    dst: str | Path,
    to: str,
    overwrite: bool = False,
    topic_map: TopicMap | None = None,
    ros_version: int = 2,
    embed_rig: bool = True,
    progress=None,
) -> ConvertStats:
    """Streams ``seq`` into ``dst``; ``progress`` is called with each message (a tqdm update).
    A ``dst`` that is the source (or a folder holding it) is refused before anything is opened:
    replacing it would delete the source's files that the target format does not carry."""
    from hybrid_vio.io.atomic import clobbers

    dst = Path(dst)
    if clobbers(dst, seq.source):
        raise OutputError(f"{dst}: is the source {seq.source} (or a folder holding it); convert into another path")
    stats = ConvertStats()
    t0 = time.perf_counter()
    writer = make_writer(to, dst, seq, overwrite, topic_map, ros_version, embed_rig)
    try:
        for m in seq.iter_encoded():
            if isinstance(m, ImuSample):
                writer.write_imu(m)
                stats.imu += 1
            elif isinstance(m, EncodedFrame):
                writer.write_encoded(m)
                stats.images += 1
                stats.image_bytes += len(m.image.data)
            elif isinstance(m, PressureSample):
                writer.write_pressure(m)
                stats.pressure += 1
            stats.messages += 1
            if progress is not None:
                progress(m)
        gt = seq.groundtruth
        tm = getattr(writer, "tm", None)
        if gt is not None and len(gt) and tm is not None and not tm.groundtruth:
            seq.report.note(f"{dst}: topic map '{tm.name}' has no ground-truth topic; {len(gt)} poses not written")
        elif gt is not None and len(gt):
            writer.write_groundtruth(body_trajectory(gt, seq) if to == "asl" else gt)
            stats.groundtruth_poses = len(gt)
        writer.close()
    except BaseException:
        writer.abort()
        raise
    if to == "asl":
        from hybrid_vio.io.atomic import publish_mode

        publish_mode(dst)  # the ASL writer's folder comes from mkdtemp
    stats.seconds = time.perf_counter() - t0
    stats.skipped = seq.report.total()
    return stats
