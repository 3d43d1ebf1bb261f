"""AQUALOC (Ferrera et al., IJRR 2019): raw archives and ROS 1 bags, Kalibr calibration,
COLMAP ground truth joined by image index.

Site folders (``Harbor_sites_sequences/``, ``Archaeological_site_sequences/``) hold
``*_calibration_files/`` (``*_camera_calib.yaml``, ``*_imu_camera_calib.yaml``,
``*_imu_noises.yaml``) and ``*_groundtruth_files/new_*_colmap_traj_sequence_0N.txt``.

Raw archives, archaeological: ``raw_data/images_sequence_N/*.png``, ``img_sequence_N.csv``
(t_ns, filename), ``imu_sequence_N.csv`` (t_ns, gx, gy, gz, ax, ay, az). Harbour:
``harbor_{img,imu,depth,mag}_sequence_0N.csv`` and ``harbor_images_sequence_0N/frame*.png``;
the depth csv is read as (t_ns, depth_m).

Ground truth lines are ``img_number tx ty tz qx qy qz qw`` (T_w_c, world <- camera): the
first column is an index into the sequence's image list (``gt_index_base`` = 0 by default:
row 0 is the first image), not a time; the pose gets that image's stamp on the IMU clock.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from hybrid_vio.data.encoded import EncodedFrame, EncodedImage
from hybrid_vio.data.messages import ImuSample, PressureSample
from hybrid_vio.data.rig import PressureModel, Rig
from hybrid_vio.data.sequence import ReadReport, Sequence
from hybrid_vio.errors import InputError
from hybrid_vio.io import ros_msgs as rm
from hybrid_vio.io.asl import _floats, _is_file
from hybrid_vio.io.fields import INT64_MAX
from hybrid_vio.io.kalibr import read_camchain, read_imu_yaml
from hybrid_vio.io.ros_sequence import RosSequence
from hybrid_vio.io.topic_map import builtin_topic_map
from hybrid_vio.trajectory import Trajectory

_SEQ_RE = re.compile(r"sequence_0*(\d+)")


def site_of(path: Path) -> str:
    s = str(path).lower()
    return "harbor" if "harbor" in s or "harbour" in s else "archaeo"


def sequence_number(path: Path) -> int | None:
    m = _SEQ_RE.findall(path.name)
    return int(m[-1]) if m else None


def _search_up(start: Path, pattern: str, site: str, levels: int = 3) -> Path | None:
    d = start if start.is_dir() else start.parent
    for _ in range(levels + 1):
        hits = sorted(p for p in d.glob(pattern) if p.is_dir())
        if len(hits) > 1:
            hits = [p for p in hits if site_of(p) == site] or hits
        if hits:
            return hits[0]
        if d.parent == d:
            break
        d = d.parent
    return None


def find_calibration(start: Path, site: str) -> tuple[Path, Path]:
    """(*_imu_camera_calib.yaml, *_imu_noises.yaml) from the nearest *_calibration_files/."""
    d = _search_up(start, "*calibration_files*", site)
    if d is None:
        raise InputError(f"{start}: no *_calibration_files/ folder found beside it or above it; pass the Kalibr files explicitly")
    cam = sorted(d.glob("*imu_camera_calib.yaml"))
    noise = sorted(d.glob("*imu_noise*.yaml"))
    if not cam or not noise:
        raise InputError(f"{d}: needs *_imu_camera_calib.yaml and *_imu_noises.yaml, has {sorted(p.name for p in d.iterdir())}")
    return cam[0], noise[0]


def find_groundtruth(start: Path, site: str, number: int | None) -> Path | None:
    d = _search_up(start, "*groundtruth_files*", site)
    if d is None or number is None:
        return None
    for p in sorted(d.glob("*colmap_traj_sequence_*.txt")):
        if sequence_number(p) == number:
            return p
    return None


def aqualoc_rig(camchain: Path, imu_noises: Path, site: str, name: str) -> Rig:
    rate = 20.0
    cams = read_camchain(camchain, rate_hz=rate)
    imu = read_imu_yaml(imu_noises)
    pressure = PressureModel(rate_hz=10.0 if site == "harbor" else 60.0)
    return Rig(
        name=name,
        cameras=cams[:1],
        imu=imu,
        pressure=pressure,
        extra={"camchain": str(camchain), "imu_noises": str(imu_noises), "site": site},
    )


def read_colmap_groundtruth(path: Path, image_stamps_ns: np.ndarray, image_list: str, index_base: int = 0) -> Trajectory:
    """COLMAP trajectory joined to image stamps: T_w_c0 poses at the indexed images' times."""
    from hybrid_vio.io.trajectory_formats import colmap_poses_at_images

    return colmap_poses_at_images(path, image_stamps_ns, image_list, index_base)


class AqualocBag(RosSequence):
    """An AQUALOC ROS 1 bag with the Kalibr files and ground truth of its site folder."""

    def __init__(
        self,
        path: str | Path,
        camchain: Path | None = None,
        imu_noises: Path | None = None,
        groundtruth: Path | None = None,
        gt_index_base: int = 0,
        topic_map=None,
        max_imu_gap_ns: int | None = None,
    ) -> None:
        path = Path(path)
        site = site_of(path)
        rig = None
        if camchain is None or imu_noises is None:
            try:
                camchain, imu_noises = find_calibration(path, site)
            except InputError:
                # an AQUALOC-layout bag that hybrid_vio wrote carries its rig; else the error stands
                from hybrid_vio.io.mcap_io import open_container
                from hybrid_vio.io.rig_yaml import rig_from_mapping
                from hybrid_vio.io.ros_sequence import embedded_layout

                rig_map, _ = embedded_layout(open_container(path))
                if rig_map is None:
                    raise
                rig = rig_from_mapping(rig_map, f"{path} (embedded rig)")
        if rig is None:
            rig = aqualoc_rig(Path(camchain), Path(imu_noises), site, f"aqualoc_{site}:{path.stem}")
        super().__init__(path, topic_map or builtin_topic_map("aqualoc"), rig, max_imu_gap_ns)
        self.gt_path = Path(groundtruth) if groundtruth else find_groundtruth(path, site, sequence_number(path))
        self.gt_index_base = gt_index_base

    def _read_groundtruth(self) -> Trajectory | None:
        if self.gt_path is None:
            return None
        topic = self.topic_map.cameras[0].image
        v = self.container.ros_version(topic)
        offset = self.rig.cameras[0].time_offset_ns
        where = f"{self.path}: topic {topic}"
        stamps = np.fromiter((rm.header_stamp_ns(raw, v, where) + offset for raw in self.container.iter_raw(topic)), dtype=np.int64)
        return read_colmap_groundtruth(self.gt_path, stamps, f"{self.path}: topic {topic}", self.gt_index_base)


def _csv_rows(path: Path, n_cols: int) -> Iterator[tuple[int, list[str]]]:
    """Rows of a csv with an optional header line (with or without '#')."""
    try:
        f = path.open("r", encoding="utf-8", newline="")
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    lines = enumerate(f, start=1)
    line_no = 0
    with f:
        while True:
            try:
                line_no, line = next(lines)
            except StopIteration:
                return
            except UnicodeDecodeError as exc:
                raise InputError(f"{path}:{line_no + 1}: not UTF-8 text ({exc.reason} at byte {exc.start} of the block read)") from None
            cells = [c.strip() for c in line.strip().split(",")]
            if not cells or not cells[0] or cells[0].startswith("#"):
                continue
            if line_no == 1 and not _is_number(cells[0]):
                continue  # a header line (a first row of numbers is data, checked like the rest)
            if len(cells) < n_cols:
                raise InputError(f"{path}:{line_no}: expected {n_cols} columns, found {len(cells)}")
            yield line_no, cells


def _is_number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False


def _int_stamp(cell: str, path: Path, line_no: int) -> int:
    try:
        t = int(cell)
    except ValueError:
        raise InputError(f"{path}:{line_no}: column 't_ns' has value '{cell}', not an integer (ns)") from None
    if abs(t) > INT64_MAX:
        raise InputError(f"{path}:{line_no}: column 't_ns' has value {t}, past the int64 range of ns stamps")
    return t


class AqualocRaw(Sequence):
    """An AQUALOC raw archive folder (either site's layout), streamed from its csv files."""

    def __init__(
        self,
        root: str | Path,
        number: int | None = None,
        camchain: Path | None = None,
        imu_noises: Path | None = None,
        groundtruth: Path | None = None,
        gt_index_base: int = 0,
        max_imu_gap_ns: int | None = None,
    ) -> None:
        self.root = Path(root)
        self.source = str(self.root)
        self.report = ReadReport()
        if max_imu_gap_ns is not None:
            self.max_imu_gap_ns = max_imu_gap_ns
        self._find_files(number)
        if camchain is None or imu_noises is None:
            camchain, imu_noises = find_calibration(self.root, self.site)
        self.rig = aqualoc_rig(Path(camchain), Path(imu_noises), self.site, f"aqualoc_{self.site}:{self.root.name}")
        self.gt_path = Path(groundtruth) if groundtruth else find_groundtruth(self.root, self.site, self.number)
        self.gt_index_base = gt_index_base
        self._counted = False

    def _find_files(self, number: int | None) -> None:
        found: dict[tuple[str, int], Path] = {}
        for pattern, site in (("harbor_img_sequence_*.csv", "harbor"), ("img_sequence_*.csv", "archaeo")):
            for p in list(self.root.glob(pattern)) + list(self.root.glob(f"*/{pattern}")):
                if site == "archaeo" and p.name.startswith("harbor_"):
                    continue
                n = sequence_number(p)
                if n is not None and (number is None or n == number):
                    found[(site, n)] = p
        if len(found) != 1:
            what = (
                "no image list (harbor_img_sequence_0N.csv or img_sequence_N.csv)"
                if not found
                else f"several sequences {sorted(found)}; pick one with number="
            )
            raise InputError(f"{self.root}: {what}")
        (self.site, self.number), self.img_csv = next(iter(found.items()))
        d = self.img_csv.parent
        nn = self.img_csv.name[len("harbor_img_") : -4] if self.site == "harbor" else self.img_csv.name[len("img_") : -4]
        prefix = "harbor_" if self.site == "harbor" else ""
        self.imu_csv = d / f"{prefix}imu_{nn}.csv"
        self.depth_csv = d / f"harbor_depth_{nn}.csv" if self.site == "harbor" else None
        candidates = [d / f"{prefix}images_{nn}", d / "raw_data" / f"images_{nn}", d.parent / f"images_{nn}"]
        self.image_dir = next((c for c in candidates if c.is_dir()), None)
        if self.image_dir is None:
            raise InputError(f"{self.img_csv}: image folder not found (looked for {[str(c) for c in candidates]})")
        if not self.imu_csv.is_file():
            raise InputError(f"{self.root}: IMU csv {self.imu_csv.name} is missing")

    def _where(self, stream: str) -> str:
        if stream == "imu":
            return str(self.imu_csv)
        if stream == "pressure":
            return str(self.depth_csv)
        return str(self.img_csv)

    def image_rows(self) -> Iterator[tuple[int, int, str]]:
        """(line number, t_ns on the camera clock, file name) of every listed image."""
        for line_no, cells in _csv_rows(self.img_csv, 2):
            yield line_no, _int_stamp(cells[0], self.img_csv, line_no), cells[1]

    def _read_images(self, cam_id: int) -> Iterator[EncodedFrame]:
        offset = self.rig.cameras[0].time_offset_ns
        missing = 0
        for _, t, name in self.image_rows():
            p = self.image_dir / Path(name).name
            if not _is_file(p):
                missing += 1
                continue
            yield EncodedFrame(t + offset, 0, EncodedImage(p.read_bytes(), "png", str(p)))
        if missing and not self._counted:
            self._counted = True
            self.report.missing_images += missing
            self.report.note(f"{self.img_csv}: {missing} listed frames have no image file in {self.image_dir}; skipped")

    def _read_imu(self) -> Iterator[ImuSample]:
        names = ("gx", "gy", "gz", "ax", "ay", "az")
        for line_no, cells in _csv_rows(self.imu_csv, 7):
            t = _int_stamp(cells[0], self.imu_csv, line_no)
            v = _floats(cells[1:7], self.imu_csv, line_no, names)
            yield ImuSample(t, np.array(v[:3]), np.array(v[3:]))

    def _read_pressure(self) -> Iterator[PressureSample]:
        if self.depth_csv is None or not self.depth_csv.is_file():
            return
        for line_no, cells in _csv_rows(self.depth_csv, 2):
            t = _int_stamp(cells[0], self.depth_csv, line_no)
            yield PressureSample(t, depth_m=_floats(cells[1:2], self.depth_csv, line_no, ("depth_m",))[0])

    @property
    def groundtruth(self) -> Trajectory | None:
        if self.gt_path is None:
            return None
        offset = self.rig.cameras[0].time_offset_ns
        stamps = np.fromiter((t + offset for _, t, _ in self.image_rows()), dtype=np.int64)
        return read_colmap_groundtruth(self.gt_path, stamps, str(self.img_csv), self.gt_index_base)
