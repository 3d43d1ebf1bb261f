"""``open_sequence``: one entry point that recognises the format of a recording."""

from __future__ import annotations

from pathlib import Path

from hybrid_vio.data.rig import Rig
from hybrid_vio.data.sequence import Sequence
from hybrid_vio.errors import InputError
from hybrid_vio.io.topic_map import TopicMap, builtin_topic_map, load_topic_map

KINDS = ("asl", "aqualoc_raw", "aqualoc_bag", "haud", "bag", "mcap")


def detect_kind(path: Path) -> str:
    if path.is_dir():
        if (path / "mav0").is_dir() or (path / "imu0").is_dir():
            return "asl"
        for pattern in ("harbor_img_sequence_*.csv", "img_sequence_*.csv"):
            if any(path.glob(pattern)) or any(path.glob(f"*/{pattern}")):
                return "aqualoc_raw"
        raise InputError(
            f"{path}: folder is neither ASL/EuRoC (mav0/) nor an AQUALOC raw archive (img_sequence_N.csv, harbor_img_sequence_0N.csv)"
        )
    from hybrid_vio.io.mcap_io import McapSource, open_container

    container = open_container(path)
    if isinstance(container, McapSource):
        return "mcap"
    if "/rtimulib_node/imu" in container.topics and "/camera/image_raw" in container.topics:
        return "aqualoc_bag"
    haud = builtin_topic_map("haud")
    if haud.imu in container.topics and all(c.image in container.topics for c in haud.cameras):
        return "haud"
    return "bag"


def _calibrated_rig(calib: tuple[str | Path, str | Path] | None, rig: str | Path | Rig | None) -> Rig | None:
    if isinstance(rig, Rig):
        return rig
    if rig is not None:
        from hybrid_vio.io.rig_yaml import load_rig

        return load_rig(rig)
    if calib is not None:
        from hybrid_vio.io.kalibr import read_camchain, read_imu_yaml

        camchain, imu_yaml = calib
        return Rig(
            name=Path(camchain).stem,
            cameras=read_camchain(camchain),
            imu=read_imu_yaml(imu_yaml),
            extra={"camchain": str(camchain), "imu": str(imu_yaml)},
        )
    return None


def open_sequence(
    path: str | Path,
    kind: str | None = None,
    topic_map: TopicMap | str | Path | None = None,
    calib: tuple[str | Path, str | Path] | None = None,
    rig: str | Path | Rig | None = None,
    groundtruth: str | Path | None = None,
    max_imu_gap_ns: int | None = None,
) -> Sequence:
    """Opens any supported recording. ``kind`` (one of KINDS) skips detection; ``topic_map``
    (a TopicMap, a YAML path or a name in configs/datasets/) overrides a file's topics;
    ``calib`` = (Kalibr camchain-imucam, Kalibr imu yaml) or ``rig`` (rig YAML) overrides the
    calibration; ``groundtruth`` names an AQUALOC COLMAP trajectory."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or folder")
    if isinstance(topic_map, (str, Path)):
        topic_map = load_topic_map(topic_map)
    kind = kind or detect_kind(path)
    if kind not in KINDS:
        raise InputError(f"kind '{kind}' is not one of {', '.join(KINDS)}")
    the_rig = _calibrated_rig(calib, rig)
    if kind == "asl":
        from hybrid_vio.io.asl import AslSequence

        seq = AslSequence(path)
        if max_imu_gap_ns is not None:
            seq.max_imu_gap_ns = max_imu_gap_ns
        return seq
    if kind in ("aqualoc_raw", "aqualoc_bag"):
        from hybrid_vio.io.aqualoc import AqualocBag, AqualocRaw

        camchain, imu_noises = calib if calib else (None, None)
        gt = Path(groundtruth) if groundtruth else None
        if kind == "aqualoc_raw":
            return AqualocRaw(path, camchain=camchain, imu_noises=imu_noises, groundtruth=gt, max_imu_gap_ns=max_imu_gap_ns)
        return AqualocBag(
            path, camchain=camchain, imu_noises=imu_noises, groundtruth=gt, topic_map=topic_map, max_imu_gap_ns=max_imu_gap_ns
        )
    from hybrid_vio.io.ros_sequence import RosSequence

    if kind == "haud" and topic_map is None:
        topic_map = builtin_topic_map("haud")
    return RosSequence(path, topic_map, the_rig, max_imu_gap_ns)
