"""run.mcap: a run folder as ROS 2 messages for Foxglove (poses, path, landmarks, images).

Topics: /hvio/pose (geometry_msgs/PoseStamped, every frame, frame_id "world"),
/hvio/keyframes (PoseStamped per keyframe), /hvio/landmarks (sensor_msgs/PointCloud2, once,
at the end), /hvio/cam0/image/compressed (the sequence's PNGs unchanged, every
`image_stride`-th frame, when the sequence folder is given) and /hvio/run_json (std_msgs/String).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hybrid_vio.data.encoded import EncodedImage
from hybrid_vio.io.mcap_io import McapWriter
from hybrid_vio.io.ros_msgs import COMPRESSED, POSE_STAMPED, STRING
from hybrid_vio.io.trajectory_formats import read_tum

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"


def _read_ply_xyz(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    end = lines.index("end_header")
    rows = [ln.split()[:3] for ln in lines[end + 1 :] if ln.strip()]
    return np.array(rows, dtype=np.float32).reshape(-1, 3)


def write_run_mcap(run_dir: str | Path, sequence_dir: str | Path | None = None, image_stride: int = 5) -> Path:
    run_dir = Path(run_dir)
    out = run_dir / "run.mcap"
    traj = read_tum(run_dir / "trajectory.tum")
    w = McapWriter(out, ros_version=2, overwrite=True)
    try:
        codec, T = w.codec, w.codec.ts.types
        for i in range(len(traj)):
            t = int(traj.t_ns[i])
            w.write_raw(
                "/hvio/pose", POSE_STAMPED, codec.encode(codec.pose_stamped(t, traj.p_w[i], traj.q_w_xyzw[i], "world", i), POSE_STAMPED), t
            )
        kf_path = run_dir / "keyframes.tum"
        if kf_path.exists() and kf_path.stat().st_size > 0:
            kfs = read_tum(kf_path)
            for i in range(len(kfs)):
                t = int(kfs.t_ns[i])
                w.write_raw(
                    "/hvio/keyframes",
                    POSE_STAMPED,
                    codec.encode(codec.pose_stamped(t, kfs.p_w[i], kfs.q_w_xyzw[i], "world", i), POSE_STAMPED),
                    t,
                )
        t_end = int(traj.t_ns[-1]) if len(traj) else 0
        pts = _read_ply_xyz(run_dir / "landmarks.ply") if (run_dir / "landmarks.ply").exists() else np.zeros((0, 3), np.float32)
        fields = [
            T["sensor_msgs/msg/PointField"](name=n, offset=4 * k, datatype=7, count=1)  # 7 = FLOAT32
            for k, n in enumerate("xyz")
        ]
        cloud = T[POINTCLOUD2](
            header=codec.header(t_end, "world"),
            height=1,
            width=len(pts),
            fields=fields,
            is_bigendian=False,
            point_step=12,
            row_step=12 * len(pts),
            data=np.frombuffer(np.ascontiguousarray(pts).tobytes(), dtype=np.uint8),
            is_dense=True,
        )
        w.write_raw("/hvio/landmarks", POINTCLOUD2, codec.encode(cloud, POINTCLOUD2), t_end)
        if sequence_dir is not None:
            cam = Path(sequence_dir) / "mav0" / "cam0"
            rows = [ln.split(",") for ln in (cam / "data.csv").read_text().splitlines() if ln and not ln.startswith("#")]
            for k, (stamp, name) in enumerate(rows[::image_stride]):
                img = EncodedImage((cam / "data" / name.strip()).read_bytes(), "png", str(cam / name))
                _, msg = codec.image(img, int(stamp), "cam0", k)
                w.write_raw("/hvio/cam0/image/compressed", COMPRESSED, codec.encode(msg, COMPRESSED), int(stamp))
        from hybrid_vio.census.mcap_markers import write_animal_markers

        write_animal_markers(w, run_dir, t_end)  # /hvio/animals, when the run has a census (docs/census.md)
        info = (run_dir / "run.json").read_text() if (run_dir / "run.json").exists() else "{}"
        w.write_raw("/hvio/run_json", STRING, codec.encode(codec.string(info), STRING), t_end)
        w.add_metadata("hvio_run", {"run_dir": str(run_dir), "status": json.loads(info).get("status", "")})
    except BaseException:
        w.abort()
        raise
    w.close()
    return out
