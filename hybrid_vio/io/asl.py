"""EuRoC / ASL folder layout: reader (streaming) and writer (atomic).

Layout (EuRoC MAV, Burri et al. IJRR 2016)::

    <root>/mav0/
      cam0/  data.csv (#timestamp [ns],filename)  data/<t_ns>.png  sensor.yaml
      cam1/  ... (stereo)
      imu0/  data.csv (#timestamp [ns],w_RS_S_x [rad s^-1],...,a_RS_S_z [m s^-2])  sensor.yaml
      state_groundtruth_estimate0/  data.csv (ns, p xyz, q wxyz, v xyz, b_w xyz, b_a xyz)
      body.yaml

Extensions of this project, in the same spirit (absent in real EuRoC, optional when read):
      pressure0/  data.csv (#timestamp [ns],pressure [Pa],depth [m])  sensor.yaml
      camK/depth/<t_ns>.png  16-bit PNG, depth along the optical axis in millimetres, 0 = none

sensor.yaml files start with OpenCV's ``%YAML:1.0`` line, which PyYAML rejects: it is
stripped before ``yaml.safe_load``. Camera stamps in data.csv are on the camera clock; the
reader adds ``time_offset_ns`` of the rig so every message is on the IMU clock.
"""

from __future__ import annotations

import csv
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import yaml

from hybrid_vio.data.encoded import EncodedFrame, EncodedImage
from hybrid_vio.data.messages import ImuSample, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.data.rig import CameraModel, ImuModel, PressureModel, Rig
from hybrid_vio.data.sequence import ReadReport, Sequence
from hybrid_vio.errors import InputError
from hybrid_vio.io.fields import INT64_MAX, matrix4, naming, number, numbers, read_text
from hybrid_vio.trajectory import Trajectory

IMU_HEADER = (
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
)
CAM_HEADER = "#timestamp [ns],filename"
PRESSURE_HEADER = "#timestamp [ns],pressure [Pa],depth [m]"
GT_HEADER = (
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
    "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]"
)
DEPTH_SCALE_MM = 1000.0
_MIN_PLAUSIBLE_NS = 100 * 1_000_000_000  # stamps below 100 s in ns are almost surely seconds

_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: ~10x faster, same safe subset

_DISTORTION_NAMES = {
    "radial-tangential": "radtan",
    "radtan": "radtan",
    "equidistant": "equidistant",
    "fisheye": "equidistant",
    "none": "none",
}


# ----------------------------------------------------------------------------- sensor.yaml


def read_sensor_yaml(path: Path) -> dict:
    """Reads an EuRoC/OpenCV-style sensor.yaml (``%YAML:1.0`` header allowed)."""
    text = read_text(path, "sensor file")
    lines = [ln for ln in text.splitlines() if not ln.startswith("%YAML")]
    try:
        data = yaml.load("\n".join(lines), Loader=_YAML_LOADER)
    except (yaml.YAMLError, RecursionError) as exc:  # RecursionError: nesting deeper than Python's stack
        raise InputError(f"{path}: not valid YAML ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping of sensor fields")
    return data


def _field(data: dict, key: str, path: Path):
    if key not in data:
        raise InputError(f"{path}: field '{key}' is missing")
    return data[key]


def _matrix4(data: dict, key: str, path: Path) -> np.ndarray:
    m = _field(data, key, path)
    if isinstance(m, dict) and "data" not in m:
        raise InputError(f"{path}: field '{key}' is not a 4x4 matrix ({m!r})")
    return matrix4(m["data"] if isinstance(m, dict) else m, str(path), key)


def _num(data: dict, key: str, path: Path, default=None, integer: bool = False) -> float | int:
    """A finite number field; ``default`` is used where the key is absent (None: required)."""
    if key not in data and default is not None:
        return default
    return number(_field(data, key, path), str(path), key, integer)


def camera_from_sensor_yaml(path: Path, name: str, time_offset_ns: int | None = None) -> CameraModel:
    """``time_offset_ns``: None takes the file's own (a hybrid_vio extension; 0 where absent)."""
    d = read_sensor_yaml(path)
    if time_offset_ns is None:
        time_offset_ns = _num(d, "time_offset_ns", path, 0, integer=True)
    if d.get("sensor_type", "camera") != "camera":
        raise InputError(f"{path}: field 'sensor_type' is '{d.get('sensor_type')}', expected 'camera'")
    model = str(_field(d, "distortion_model", path))
    if model not in _DISTORTION_NAMES:
        raise InputError(f"{path}: field 'distortion_model' is '{model}', expected one of {sorted(_DISTORTION_NAMES)}")
    if str(d.get("camera_model", "pinhole")) != "pinhole":
        raise InputError(f"{path}: field 'camera_model' is '{d.get('camera_model')}', only 'pinhole' is supported")
    fu, fv, cu, cv = numbers(_field(d, "intrinsics", path), str(path), "intrinsics", 4)
    width, height = numbers(_field(d, "resolution", path), str(path), "resolution", 2, integer=True)
    distortion = numbers(d.get("distortion_coefficients", []), str(path), "distortion_coefficients")
    with naming(path):
        return CameraModel(
            name=name,
            width=width,
            height=height,
            fx=fu,
            fy=fv,
            cx=cu,
            cy=cv,
            distortion_model=_DISTORTION_NAMES[model],  # type: ignore[arg-type]
            distortion=tuple(distortion),
            T_b_c=_matrix4(d, "T_BS", path),
            time_offset_ns=time_offset_ns,
            rate_hz=_num(d, "rate_hz", path, 20.0),
        )


def imu_from_sensor_yaml(path: Path) -> ImuModel:
    d = read_sensor_yaml(path)
    T = _matrix4(d, "T_BS", path)
    if not np.allclose(T, np.eye(4), atol=1e-9):
        raise InputError(f"{path}: field 'T_BS' of the IMU must be identity (body = IMU frame), got {T.tolist()}")
    with naming(path):
        return ImuModel(
            gyro_noise_density=_num(d, "gyroscope_noise_density", path),
            accel_noise_density=_num(d, "accelerometer_noise_density", path),
            gyro_random_walk=_num(d, "gyroscope_random_walk", path),
            accel_random_walk=_num(d, "accelerometer_random_walk", path),
            rate_hz=_num(d, "rate_hz", path, 200.0),
        )


def pressure_from_sensor_yaml(path: Path) -> PressureModel:
    p = read_sensor_yaml(path)
    with naming(path):
        return PressureModel(
            rate_hz=_num(p, "rate_hz", path, 10.0),
            noise_pa=_num(p, "noise_pa", path, 0.0),
            water_density_kgpm3=_num(p, "water_density_kgpm3", path, 1025.0),
            surface_pressure_pa=_num(p, "surface_pressure_pa", path, 101325.0),
        )


def _yaml_matrix(T: np.ndarray) -> str:
    rows = [", ".join(repr(float(v)) for v in row) for row in np.asarray(T)]  # repr: exact round trip
    return "T_BS:\n  cols: 4\n  rows: 4\n  data: [" + ",\n         ".join(rows) + "]\n"


def camera_sensor_yaml(cam: CameraModel) -> str:
    model = {"radtan": "radial-tangential", "equidistant": "equidistant", "none": "none"}[cam.distortion_model]
    return (
        "%YAML:1.0\nsensor_type: camera\ncomment: written by hybrid_vio\n\n"
        + _yaml_matrix(cam.T_b_c)
        + f"\nrate_hz: {cam.rate_hz:g}\nresolution: [{cam.width}, {cam.height}]\ncamera_model: pinhole\n"
        f"intrinsics: [{cam.fx!r}, {cam.fy!r}, {cam.cx!r}, {cam.cy!r}] #fu, fv, cu, cv\n"
        f"distortion_model: {model}\n"
        f"distortion_coefficients: [{', '.join(repr(c) for c in cam.distortion)}]\n"
        f"time_offset_ns: {cam.time_offset_ns}  # hybrid_vio: t_imu = t_cam + offset\n"
    )


def imu_sensor_yaml(imu: ImuModel) -> str:
    return (
        "%YAML:1.0\nsensor_type: imu\ncomment: written by hybrid_vio\n\n" + _yaml_matrix(np.eye(4)) + f"rate_hz: {imu.rate_hz:g}\n\n"
        f"gyroscope_noise_density: {imu.gyro_noise_density:.6e}     # [ rad / s / sqrt(Hz) ]\n"
        f"gyroscope_random_walk: {imu.gyro_random_walk:.6e}       # [ rad / s^2 / sqrt(Hz) ]\n"
        f"accelerometer_noise_density: {imu.accel_noise_density:.6e}  # [ m / s^2 / sqrt(Hz) ]\n"
        f"accelerometer_random_walk: {imu.accel_random_walk:.6e}    # [ m / s^3 / sqrt(Hz) ]\n"
    )


# ----------------------------------------------------------------------------- CSV helpers


def _read_rows(path: Path, n_cols: int, what: str) -> Iterator[tuple[int, list[str]]]:
    """Yields (line number, cells) of a headered CSV, checking the column count."""
    try:
        f = path.open("r", encoding="utf-8", newline="")
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    line_no = 0
    with f:
        rows = enumerate(csv.reader(f), start=1)
        while True:
            try:
                line_no, row = next(rows)
            except StopIteration:
                return
            except (UnicodeDecodeError, csv.Error) as exc:  # bytes that are not UTF-8, a NUL
                raise InputError(f"{path}:{line_no + 1}: {what} is not a readable CSV line ({exc})") from None
            if not row or row[0].lstrip().startswith("#"):
                continue
            if len(row) < n_cols:
                raise InputError(f"{path}:{line_no}: expected {n_cols} columns, found {len(row)}")
            yield line_no, [c.strip() for c in row]


def _stamp(cell: str, path: Path, line_no: int, previous: int | None, column: str = "timestamp") -> int:
    try:
        t = int(cell)
    except ValueError:
        raise InputError(f"{path}:{line_no}: column '{column}' has value '{cell}', not an integer (ns)") from None
    if t < _MIN_PLAUSIBLE_NS:
        raise InputError(f"{path}:{line_no}: column '{column}' has value {t}, which looks like seconds, not ns")
    if t > INT64_MAX:
        raise InputError(f"{path}:{line_no}: column '{column}' has value {t}, past the int64 range of ns stamps")
    if previous is not None and t <= previous:
        kind = "duplicated" if t == previous else "not increasing"
        raise InputError(f"{path}:{line_no}: column '{column}' value {t} ns is {kind} (previous {previous} ns)")
    return t


def _floats(cells: list[str], path: Path, line_no: int, names: tuple[str, ...]) -> list[float]:
    out = []
    for cell, name in zip(cells, names):
        try:
            v = float(cell)
        except ValueError:
            raise InputError(f"{path}:{line_no}: column '{name}' has value '{cell}', not a number") from None
        if not np.isfinite(v):
            raise InputError(f"{path}:{line_no}: column '{name}' is not finite ('{cell}')")
        out.append(v)
    return out


def _is_file(path: Path) -> bool:
    """False for a name no file can have (a NUL byte, too long) as for a missing file."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


# ----------------------------------------------------------------------------- reader


class AslSequence(Sequence):
    """Streams an ASL folder as time-ordered messages without loading the dive into memory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.mav0 = self.root / "mav0" if (self.root / "mav0").is_dir() else self.root
        if not (self.mav0 / "imu0").is_dir():
            raise InputError(f"{self.root}: not an ASL folder (no mav0/imu0)")
        self.source = str(self.root)
        self.report = ReadReport()
        self._counted: set[int] = set()
        self.rig = self._read_rig()

    def _read_rig(self) -> Rig:
        cams = []
        for k in range(4):
            d = self.mav0 / f"cam{k}"
            if not d.is_dir():
                break
            cams.append(camera_from_sensor_yaml(d / "sensor.yaml", f"cam{k}"))
        if not cams:
            raise InputError(f"{self.mav0}: no camera folder cam0")
        imu = imu_from_sensor_yaml(self.mav0 / "imu0" / "sensor.yaml")
        pressure = None
        if (self.mav0 / "pressure0" / "sensor.yaml").exists():
            pressure = pressure_from_sensor_yaml(self.mav0 / "pressure0" / "sensor.yaml")
        name = self.root.name
        body = self.mav0 / "body.yaml"
        if body.exists():  # our writer records the rig's name there
            for line in body.read_text(encoding="utf-8", errors="replace").splitlines():
                if line.startswith("comment: hybrid_vio rig "):
                    name = line[len("comment: hybrid_vio rig ") :].strip() or name
        return Rig(name=name, cameras=tuple(cams), imu=imu, pressure=pressure)

    def _where(self, stream: str) -> str:
        folder = {"imu": "imu0", "pressure": "pressure0"}.get(stream, stream)
        return f"{self.mav0 / folder / 'data.csv'}"

    # Individual streams -------------------------------------------------------------
    def _read_imu(self) -> Iterator[ImuSample]:
        path = self.mav0 / "imu0" / "data.csv"
        prev = None
        names = ("w_RS_S_x", "w_RS_S_y", "w_RS_S_z", "a_RS_S_x", "a_RS_S_y", "a_RS_S_z")
        for line_no, cells in _read_rows(path, 7, "IMU data"):
            t = _stamp(cells[0], path, line_no, prev)
            v = _floats(cells[1:7], path, line_no, names)
            prev = t
            yield ImuSample(t, np.array(v[:3]), np.array(v[3:]))

    def camera_index(self, cam_id: int) -> list[tuple[int, Path]]:
        """(t_ns on the IMU clock, image path) of a camera; rows without image are skipped."""
        return list(self._camera_rows(cam_id))

    def _camera_rows(self, cam_id: int) -> Iterator[tuple[int, Path]]:
        d = self.mav0 / f"cam{cam_id}"
        path = d / "data.csv"
        offset = self.rig.cameras[cam_id].time_offset_ns
        prev = None
        missing = 0
        for line_no, cells in _read_rows(path, 2, "image list"):
            t = _stamp(cells[0], path, line_no, prev)
            prev = t
            img = d / "data" / cells[1]
            if not _is_file(img):
                missing += 1
                continue
            yield t + offset, img
        if missing and cam_id not in self._counted:  # count once however often a stream is read
            self._counted.add(cam_id)
            self.report.missing_images += missing
            self.report.note(f"{path}: {missing} listed frames have no image file; skipped")

    def _read_images(self, cam_id: int) -> Iterator[EncodedFrame]:
        for t, p in self._camera_rows(cam_id):
            try:
                data = p.read_bytes()
            except OSError as exc:
                raise InputError(f"{p}: cannot read image ({exc.strerror})") from None
            fmt = "jpeg" if p.suffix.lower() in (".jpg", ".jpeg") else "png"
            yield EncodedFrame(t, cam_id, EncodedImage(data, fmt, str(p)))

    def _read_pressure(self) -> Iterator[PressureSample]:
        path = self.mav0 / "pressure0" / "data.csv"
        if not path.exists():
            return
        prev = None
        for line_no, cells in _read_rows(path, 3, "pressure data"):
            t = _stamp(cells[0], path, line_no, prev)
            prev = t
            pa, depth = (_floats([c], path, line_no, (n,))[0] if c else None for c, n in zip(cells[1:3], ("pressure", "depth")))
            if pa is None and depth is None:
                raise InputError(f"{path}:{line_no}: columns 'pressure' and 'depth' are both empty")
            yield PressureSample(t, pa, depth)

    @property
    def groundtruth(self) -> Trajectory | None:
        path = self.mav0 / "state_groundtruth_estimate0" / "data.csv"
        if not path.exists():
            return None
        t, p, q, v = [], [], [], []
        prev = None
        names = tuple(c.strip().split(" ")[0] for c in GT_HEADER.split(",")[1:11])
        for line_no, cells in _read_rows(path, 8, "ground truth"):
            ti = _stamp(cells[0], path, line_no, prev)
            prev = ti
            vals = _floats(cells[1:11] if len(cells) >= 11 else cells[1:8], path, line_no, names)
            t.append(ti)
            p.append(vals[0:3])
            q.append([vals[4], vals[5], vals[6], vals[3]])  # file: w x y z -> memory: x y z w
            if len(vals) >= 10:
                v.append(vals[7:10])
        return Trajectory(
            np.array(t, dtype=np.int64),
            np.array(p),
            np.array(q),
            frame="b",
            source=str(path),
            v_w=np.array(v) if len(v) == len(t) else None,
        )

    def depth(self, cam_id: int, t_ns: int) -> np.ndarray | None:
        """Depth map in metres (NaN where unknown) for a frame stamp on the IMU clock."""
        cam = self.rig.cameras[cam_id]
        path = self.mav0 / f"cam{cam_id}" / "depth" / f"{t_ns - cam.time_offset_ns}.png"
        if not path.exists():
            return None
        try:
            raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        except cv2.error as exc:  # OpenCV refuses a header with an absurd size this way
            raise InputError(f"{path}: depth map does not decode ({exc.err})") from None
        if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
            raise InputError(f"{path}: depth map must be a 16-bit single-channel PNG (mm)")
        if raw.shape != (cam.height, cam.width):
            raise InputError(
                f"{path}: depth map is {raw.shape[1]}x{raw.shape[0]}, {cam.name}'s calibrated resolution is {cam.width}x{cam.height}"
            )
        out = raw.astype(np.float32) / DEPTH_SCALE_MM
        out[raw == 0] = np.nan
        return out


# ----------------------------------------------------------------------------- writer


class AslWriter:
    """Writes an ASL folder atomically: everything goes to a temporary sibling folder that is
    renamed to ``root`` on a clean close; on an error nothing half-written is left behind.

    Usage::

        with AslWriter(out_dir, rig) as w:
            w.write_imu(sample); w.write_frame(frame); w.write_groundtruth(traj, b_g, b_a)
    """

    def __init__(self, root: str | Path, rig: Rig, overwrite: bool = False, png_compression: int = 1) -> None:
        self.root = Path(root)
        self.rig = rig
        self.overwrite = overwrite
        self.png_params = [cv2.IMWRITE_PNG_COMPRESSION, int(png_compression)]
        if self.root.exists() and not overwrite:
            raise InputError(f"{self.root}: output exists (pass overwrite)")
        self.root.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.root.name}.tmp-", dir=self.root.parent))
        self.mav0 = self.tmp / "mav0"
        self._files: dict[str, object] = {}
        self._last_t: dict[str, int] = {}
        self._write_static()

    def _write_static(self) -> None:
        self.mav0.mkdir()
        (self.mav0 / "body.yaml").write_text("%YAML:1.0\ncomment: hybrid_vio rig " + self.rig.name + "\n")
        imu_dir = self.mav0 / "imu0"
        imu_dir.mkdir()
        (imu_dir / "sensor.yaml").write_text(imu_sensor_yaml(self.rig.imu))
        self._open("imu0", imu_dir / "data.csv", IMU_HEADER)
        for k, cam in enumerate(self.rig.cameras):
            d = self.mav0 / f"cam{k}"
            (d / "data").mkdir(parents=True)
            (d / "sensor.yaml").write_text(camera_sensor_yaml(cam))
            self._open(f"cam{k}", d / "data.csv", CAM_HEADER)
        if self.rig.pressure is not None:
            d = self.mav0 / "pressure0"
            d.mkdir()
            p = self.rig.pressure
            (d / "sensor.yaml").write_text(
                "%YAML:1.0\nsensor_type: pressure\ncomment: hybrid_vio extension of the ASL layout\n"
                f"rate_hz: {p.rate_hz:g}\nnoise_pa: {p.noise_pa:g}\nwater_density_kgpm3: {p.water_density_kgpm3:g}\n"
                f"surface_pressure_pa: {p.surface_pressure_pa:g}\n"
            )
            self._open("pressure0", d / "data.csv", PRESSURE_HEADER)

    def _open(self, key: str, path: Path, header: str) -> None:
        f = path.open("w", encoding="utf-8", newline="")
        f.write(header + "\n")
        self._files[key] = f

    def _check_time(self, key: str, t_ns: int) -> None:
        prev = self._last_t.get(key)
        if prev is not None and t_ns <= prev:
            raise InputError(f"{self.root}: {key} stamp {t_ns} ns is not after the previous {prev} ns")
        self._last_t[key] = t_ns

    def write_imu(self, s: ImuSample) -> None:
        self._check_time("imu0", s.t_ns)
        values = (*s.gyro_b_radps, *s.accel_b_mps2)
        # repr of a Python float round-trips exactly: the file holds the same doubles.
        self._files["imu0"].write(f"{int(s.t_ns)}," + ",".join(repr(float(v)) for v in values) + "\n")

    def write_frame(self, frame: MonoFrame | StereoFrame) -> None:
        images = [(frame.cam_id, frame.image)] if isinstance(frame, MonoFrame) else [(0, frame.left), (1, frame.right)]
        for cam_id, image in images:
            cam = self.rig.cameras[cam_id]
            if image.shape[:2] != (cam.height, cam.width):
                raise InputError(
                    f"{self.root}: cam{cam_id} image at {frame.t_ns} ns is "
                    f"{image.shape[1]}x{image.shape[0]}, the rig says {cam.width}x{cam.height}"
                )
            t_cam = frame.t_ns - cam.time_offset_ns
            key = f"cam{cam_id}"
            self._check_time(key, t_cam)
            name = f"{t_cam}.png"
            if not cv2.imwrite(str(self.mav0 / key / "data" / name), image, self.png_params):
                raise InputError(f"{self.root}: could not encode cam{cam_id} image at {frame.t_ns} ns")
            self._files[key].write(f"{t_cam},{name}\n")

    def write_image_bytes(self, cam_id: int, t_ns: int, png_bytes: bytes) -> None:
        """Writes an already-encoded PNG unchanged (lossless conversion keeps bytes identical)."""
        cam = self.rig.cameras[cam_id]
        t_cam = t_ns - cam.time_offset_ns
        key = f"cam{cam_id}"
        self._check_time(key, t_cam)
        name = f"{t_cam}.png"
        (self.mav0 / key / "data" / name).write_bytes(png_bytes)
        self._files[key].write(f"{t_cam},{name}\n")

    def write_encoded(self, frame: EncodedFrame) -> None:
        """Writes an image as its source stored it: PNG bytes unchanged, anything else as PNG."""
        cam = self.rig.cameras[frame.cam_id]
        w, h = frame.image.size()
        if (w, h) != (cam.width, cam.height):
            raise InputError(f"{self.root}: cam{frame.cam_id} image at {frame.t_ns} ns is {w}x{h}, the rig says {cam.width}x{cam.height}")
        self.write_image_bytes(frame.cam_id, frame.t_ns, frame.image.to_png(self.png_params[1]))

    def write_depth(self, cam_id: int, t_ns: int, depth_m: np.ndarray) -> None:
        """Depth along the optical axis, metres (NaN/<=0 = unknown), stored as 16-bit mm PNG."""
        cam = self.rig.cameras[cam_id]
        d = self.mav0 / f"cam{cam_id}" / "depth"
        d.mkdir(exist_ok=True)
        mm = np.nan_to_num(np.asarray(depth_m, dtype=np.float64) * DEPTH_SCALE_MM, nan=0.0)
        mm = np.clip(np.rint(mm), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(d / f"{t_ns - cam.time_offset_ns}.png"), mm, self.png_params)

    def write_pressure(self, s: PressureSample) -> None:
        if "pressure0" not in self._files:
            raise InputError(f"{self.root}: the rig has no pressure sensor")
        self._check_time("pressure0", s.t_ns)
        pa = "" if s.pressure_pa is None else repr(float(s.pressure_pa))
        depth = "" if s.depth_m is None else repr(float(s.depth_m))
        self._files["pressure0"].write(f"{s.t_ns},{pa},{depth}\n")

    def write_groundtruth(self, traj: Trajectory, b_g: np.ndarray | None = None, b_a: np.ndarray | None = None) -> None:
        """Body poses T_w_b (+ velocity, biases) in the EuRoC ground-truth layout."""
        d = self.mav0 / "state_groundtruth_estimate0"
        d.mkdir(exist_ok=True)
        (d / "sensor.yaml").write_text(
            "%YAML:1.0\nsensor_type: visual-inertial\ncomment: hybrid_vio ground truth\n" + _yaml_matrix(np.eye(4))
        )
        n = len(traj)
        v = traj.v_w if traj.v_w is not None else np.zeros((n, 3))
        bg = np.zeros((n, 3)) if b_g is None else np.broadcast_to(b_g, (n, 3))
        ba = np.zeros((n, 3)) if b_a is None else np.broadcast_to(b_a, (n, 3))
        q = traj.q_w_xyzw
        with (d / "data.csv").open("w", encoding="utf-8") as f:
            f.write(GT_HEADER + "\n")
            for i in range(n):
                vals = [*traj.p_w[i], q[i, 3], q[i, 0], q[i, 1], q[i, 2], *v[i], *bg[i], *ba[i]]
                f.write(f"{int(traj.t_ns[i])}," + ",".join(repr(float(x)) for x in vals) + "\n")

    def close(self) -> None:
        for f in self._files.values():
            f.close()
        if self.root.exists():
            shutil.rmtree(self.root)
        os.replace(self.tmp, self.root)

    def abort(self) -> None:
        for f in self._files.values():
            f.close()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> AslWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
