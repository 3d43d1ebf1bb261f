"""Property-based bad-input tests for every reader (issue #16, scope 6).

Each case mutates a small, valid recording built once in a tmp folder (a cut, a flipped or
spliced byte, a NaN/inf/junk field, stamps swapped, repeated or dropped, an image of another
size or no image, a missing file), then reads it to the end: every message, the ground
truth, depth maps. The property: the read ends either cleanly, with every message finite,
in time order and of the rig's image size, or in the package's typed error (HvioError)
whose message names the file. Any other exception, a hang (watchdog) or a NaN that gets
through fails the test and hypothesis shrinks it to the smallest mutation.

Cases are reproducible (derandomize=True: a fixed seed per test, no example database).
HVIO_FUZZ_SCALE=10 runs ten times the cases for a deeper local search.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import shutil
import signal
import sys
import tempfile
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from io_synth import mono_rig, stereo_rig, streams, write_all, write_aqualoc_raw, write_colmap, write_kalibr

from hybrid_vio.data.messages import ImuSample, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.data.rig import PressureModel, Rig
from hybrid_vio.data.sequence import MIN_PLAUSIBLE_NS
from hybrid_vio.errors import ConfigError, HvioError, InputError
from hybrid_vio.io import open_sequence
from hybrid_vio.io import ros_msgs as rm
from hybrid_vio.io.asl import AslSequence, AslWriter
from hybrid_vio.io.kalibr import read_camchain, read_imu_yaml
from hybrid_vio.io.rig_yaml import load_rig, write_rig

SCALE = float(os.environ.get("HVIO_FUZZ_SCALE", "1"))
HANG_S = 20.0  # one read of these tiny fixtures takes milliseconds; this long is a hang
INT64_MAX = 2**63 - 1
# the readers warn about the oddities they skip; numpy about the 1e30s checked on their way
pytestmark = [pytest.mark.filterwarnings("ignore::UserWarning"), pytest.mark.filterwarnings("ignore::RuntimeWarning")]


def run_property(fixture, n: int, shrink: bool = True, read=None, names: tuple[str, ...] = ()) -> Counter:
    """The property over n cases (times HVIO_FUZZ_SCALE), reproducibly: each mutation of the
    fixture reads cleanly or ends in a typed error naming a file under its root or in
    ``names`` (fixture.check). ``read`` replaces the fixture's own read. Returns how many
    cases ended 'clean' and in an 'error'."""
    phases = list(Phase) if shrink else [Phase.generate]

    @settings(
        max_examples=max(1, int(n * SCALE)),
        deadline=None,
        derandomize=True,
        database=None,
        phases=phases,
        report_multiple_bugs=False,
        suppress_health_check=list(HealthCheck),
        print_blob=False,
    )
    @given(edits=fixture.cases)
    def prop(edits):
        outcomes[fixture.check(edits, read or fixture.read, names)] += 1

    outcomes: Counter = Counter()
    prop()
    return outcomes


# ----------------------------------------------------------------------------- mutations

_FRAC = st.floats(0.0, 1.0)
BYTE_MUTATION = st.one_of(
    st.tuples(st.just("cut"), _FRAC),
    st.tuples(st.just("flip"), _FRAC, st.integers(1, 255)),
    st.tuples(st.just("splice"), _FRAC, st.binary(min_size=1, max_size=8)),
    st.tuples(st.just("delete"), _FRAC, st.integers(1, 64)),
)
BAD_CELLS = (
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+Infinity",
    "1e999",
    "-1e999",
    "",
    " ",
    "abc",
    "0x1f",
    "1_0",
    "--1",
    "9" * 25,
    "-1",
    "0",
    "1.5",
    "1600000000",
    "1e18",
    "\x00",
    "\u00e9",
    "1600000000000000000.5",
)
BAD_VALUES = (
    "nan",
    ".nan",
    ".inf",
    "-.inf",
    "-1",
    "0",
    "1e400",
    "[]",
    "{}",
    "[1, 2]",
    "[.nan, 1, 2, 3]",
    "null",
    "abc",
    "true",
    "'12'",
    "[[1, 2], [3]]",
    "{a: 1}",
    "9" * 25,
    "&a [*a]",
    "!!binary AAAA",
    "[1, 2, 3, 4]",
    "[0, 0]",
    "[64, 40]",
    "[-64, 40]",
    "pinhole",
    "omni",
    "radtan",
    "fisheye",
    "none",
    "- x",
    ": :",
)
_BAD_CELL = st.tuples(
    st.just("cell"),
    _FRAC,
    st.integers(0, 17),
    st.one_of(st.sampled_from(BAD_CELLS), st.sampled_from(("nan", "inf", "-inf")), st.text(max_size=6)),
)
CSV_MUTATION = st.one_of(
    _BAD_CELL,
    _BAD_CELL,
    _BAD_CELL,  # the most telling edit: weighted up
    st.tuples(st.just("swap"), _FRAC),
    st.tuples(st.just("repeat"), _FRAC),
    st.tuples(st.just("drop"), _FRAC),
    st.tuples(st.just("drop_cell"), _FRAC),
    st.tuples(st.just("add_cell"), _FRAC, st.sampled_from(BAD_CELLS)),
    st.tuples(st.just("stamp"), _FRAC, st.integers(-2 * 10**9, 2 * 10**9)),
    st.tuples(st.just("bytes"), BYTE_MUTATION),
)
YAML_MUTATION = st.one_of(
    st.tuples(st.just("value"), _FRAC, st.one_of(st.sampled_from(BAD_VALUES), st.text(max_size=6))),
    st.tuples(st.just("drop"), _FRAC),
    st.tuples(st.just("repeat"), _FRAC),
    st.tuples(st.just("indent"), _FRAC),
    st.tuples(st.just("bytes"), BYTE_MUTATION),
)
IMAGE_MUTATION = st.one_of(
    st.tuples(st.just("bytes"), BYTE_MUTATION),
    st.tuples(st.just("size"), st.integers(1, 80), st.integers(1, 60)),  # a valid PNG of another size
    st.tuples(st.just("header_size"), st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1)),  # IHDR lies
    st.tuples(st.just("kind"), st.sampled_from(["uint16", "bgr", "jpeg", "empty", "text"])),
)


def _pos(data, frac: float, end_ok: bool = False) -> int:
    n = len(data)
    return min(int(frac * (n + end_ok)), n if end_ok else max(n - 1, 0))


def mutate_bytes(data: bytes, m) -> bytes:
    kind = m[0]
    if kind == "cut":
        return data[: _pos(data, m[1], end_ok=True)]
    if not data:
        return data
    i = _pos(data, m[1])
    if kind == "flip":
        return data[:i] + bytes([data[i] ^ m[2]]) + data[i + 1 :]
    if kind == "splice":
        return data[:i] + m[2] + data[i:]
    return data[:i] + data[i + m[2] :]  # delete


def mutate_csv(data: bytes, m) -> bytes:
    if m[0] == "bytes":
        return mutate_bytes(data, m[1])
    lines = data.decode("utf-8", "surrogateescape").split("\n")
    body = [k for k, ln in enumerate(lines) if ln and not ln.startswith("#")] or [0]
    k = body[_pos(body, m[1])]
    cells = lines[k].split(",")
    kind = m[0]
    if kind == "cell":
        cells[m[2] % len(cells)] = m[3]
    elif kind == "swap" and k + 1 < len(lines):
        lines[k], lines[k + 1] = lines[k + 1], lines[k]
    elif kind == "repeat":
        lines.insert(k, lines[k])
    elif kind == "drop":
        del lines[k]
    elif kind == "drop_cell":
        cells = cells[:-1]
    elif kind == "add_cell":
        cells.append(m[2])
    elif kind == "stamp" and cells[0].strip().isdigit():
        cells[0] = str(int(cells[0]) + m[2])
    if kind in ("cell", "drop_cell", "add_cell", "stamp"):
        lines[k] = ",".join(cells)
    return "\n".join(lines).encode("utf-8", "surrogateescape")


def mutate_yaml(data: bytes, m) -> bytes:
    if m[0] == "bytes":
        return mutate_bytes(data, m[1])
    lines = data.decode("utf-8", "surrogateescape").split("\n")
    k = _pos(lines, m[1])
    kind = m[0]
    if kind == "value":
        head, sep, _ = lines[k].partition(":")
        lines[k] = f"{head}: {m[2]}" if sep else f"  {m[2]}"
    elif kind == "drop":
        del lines[k]
    elif kind == "repeat":
        lines.insert(k, lines[k])
    else:  # indent
        lines[k] = "   " + lines[k]
    return "\n".join(lines).encode("utf-8", "surrogateescape")


def _png(img: np.ndarray) -> bytes:
    return cv2.imencode(".png", img)[1].tobytes()


def mutate_image(data: bytes, m) -> bytes:
    kind = m[0]
    if kind == "bytes":
        return mutate_bytes(data, m[1])
    if kind == "size":
        return _png(np.full((m[2], m[1]), 7, np.uint8))
    if kind == "header_size":  # width/height of IHDR (bytes 16..24) rewritten, CRC left stale
        return data[:16] + m[1].to_bytes(4, "big") + m[2].to_bytes(4, "big") + data[24:]
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE) if data else None
    if img is None:  # an earlier edit broke it already
        img = np.zeros((40, 64), np.uint8)
    return {
        "uint16": lambda: _png(img.astype(np.uint16) * 200),
        "bgr": lambda: _png(cv2.merge([img] * 3)),
        "jpeg": lambda: cv2.imencode(".jpg", img)[1].tobytes(),
        "empty": lambda: b"",
        "text": lambda: b"not an image\n",
    }[m[1]]()


MUTATORS = {"csv": mutate_csv, "yaml": mutate_yaml, "png": mutate_image, "txt": mutate_csv}
STRATEGIES = {"csv": CSV_MUTATION, "yaml": YAML_MUTATION, "png": IMAGE_MUTATION, "txt": CSV_MUTATION}


def file_cases(files: dict[str, str], max_edits: int = 2):
    """Lists of (relative file, mutation): files maps each fixture file to its kind (csv, yaml,
    png, txt); a mutation may also be ('missing',): the file is deleted."""
    by_kind: dict[str, list[str]] = {}
    for name in sorted(files):
        by_kind.setdefault(files[name], []).append(name)

    @st.composite
    def one(draw):  # a kind first, then a file of it: seven PNGs do not drown two CSVs
        name = draw(st.sampled_from(by_kind[draw(st.sampled_from(sorted(by_kind)))]))
        m = draw(st.one_of(STRATEGIES[files[name]], st.just(("missing",))))
        return name, m

    return st.lists(one(), min_size=1, max_size=max_edits)


@contextmanager
def mutated(root: Path, originals: dict[str, bytes], kinds: dict[str, str], edits):
    """Applies the edits to the fixture (each file written once), restores it afterwards."""
    new: dict[str, bytes | None] = {}
    for name, m in edits:
        if m == ("missing",):
            new[name] = None
        else:
            base = new.get(name) if new.get(name) is not None else originals[name]
            new[name] = MUTATORS[kinds[name]](base, m)
    try:
        for name, data in new.items():
            if data is None:
                (root / name).unlink()
            else:
                (root / name).write_bytes(data)
        yield
    finally:
        for name in new:
            (root / name).write_bytes(originals[name])


class ReadHang(BaseException):
    """Raised by the watchdog; a BaseException so no reader's `except Exception` hides it."""


@contextmanager
def watchdog(seconds: float | None = None):
    seconds = seconds or HANG_S

    def fire(signum, frame):
        raise ReadHang(f"the read took over {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# ----------------------------------------------------------------------------- the property


def check_rig(rig: Rig) -> None:
    """A rig from a clean read holds only finite numbers."""
    for c in rig.cameras:
        values = [c.fx, c.fy, c.cx, c.cy, c.rate_hz, *c.distortion, *np.ravel(c.T_b_c)]
        assert all(math.isfinite(v) for v in values), f"{c.name}: non-finite calibration {values}"
        assert c.width > 0 and c.height > 0 and isinstance(c.time_offset_ns, int)
    i = rig.imu
    assert all(math.isfinite(v) for v in (i.gyro_noise_density, i.accel_noise_density, i.gyro_random_walk, i.accel_random_walk, i.rate_hz))
    if rig.pressure is not None:
        p = rig.pressure
        assert all(math.isfinite(v) for v in (p.rate_hz, p.noise_pa, p.water_density_kgpm3, p.surface_pressure_pa))


def _check_stamp(t, last: dict, key: str) -> None:
    assert isinstance(t, (int, np.integer)) and MIN_PLAUSIBLE_NS <= t <= INT64_MAX, f"{key}: stamp {t!r}"
    assert t > last.get(key, -1), f"{key}: stamp {t} after {last.get(key)}"
    last[key] = t


def read_fully(seq) -> int:
    """Reads a Sequence to its end, checking what a clean read may hand on; returns the count."""
    check_rig(seq.rig)
    sizes = [(c.height, c.width) for c in seq.rig.cameras]
    last: dict[str, int] = {}
    n = 0
    for m in seq.iter_messages():
        _check_stamp(m.t_ns, last, type(m).__name__)
        if isinstance(m, ImuSample):
            assert m.gyro_b_radps.shape == (3,) and m.accel_b_mps2.shape == (3,)
            assert np.isfinite(m.gyro_b_radps).all() and np.isfinite(m.accel_b_mps2).all(), m
        elif isinstance(m, PressureSample):
            assert m.pressure_pa is not None or m.depth_m is not None
            assert all(v is None or math.isfinite(v) for v in (m.pressure_pa, m.depth_m)), m
        elif isinstance(m, MonoFrame):
            assert m.image.shape[:2] == sizes[m.cam_id]
        else:
            assert isinstance(m, StereoFrame) and m.left.shape[:2] == sizes[0] and m.right.shape[:2] == sizes[1]
        if isinstance(m, (MonoFrame, StereoFrame)) and isinstance(seq, AslSequence):
            depth = seq.depth(0, m.t_ns)
            assert depth is None or depth.shape == sizes[0]
        n += 1
    gt = seq.groundtruth  # the Trajectory checks its own stamps, finiteness and unit quaternions
    assert gt is None or gt.t_ns.dtype == np.int64
    return n


def typed_or_clean(read, names: tuple[str, ...]) -> str:
    """Runs ``read`` under the watchdog: 'clean', or 'error' for an HvioError naming one of
    ``names`` (files). Anything else propagates: that is the failure the tests look for."""
    try:
        with watchdog():
            read()
    except HvioError as exc:
        msg = str(exc)
        assert any(name in msg for name in names), f"error names no file of {names}: {msg}"
        return "error"
    return "clean"


# ----------------------------------------------------------------------------- ASL / EuRoC


class FileFixture:
    """A recording's files (relative name -> kind, original bytes) under root."""

    def __init__(self, root: Path, kinds: dict[str, str], originals: dict[str, bytes]) -> None:
        self.root, self.kinds, self.originals = root, kinds, originals
        self.cases = file_cases(kinds)

    def __repr__(self) -> str:  # hypothesis prints it with a failing case
        return f"FileFixture({self.root})"

    def check(self, edits, read, names: tuple[str, ...] = ()) -> str:
        with mutated(self.root, self.originals, self.kinds, edits):
            return typed_or_clean(read, (str(self.root), *names))


def file_fixture(root: Path, pattern_kinds: dict[str, str]) -> FileFixture:
    kinds = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            kinds[str(p.relative_to(root))] = pattern_kinds.get(p.suffix, "txt")
    return FileFixture(root, kinds, {k: (root / k).read_bytes() for k in kinds})


def first_files(root: Path, folder: str, keep: int) -> None:
    """Deletes all but ``keep`` image files of a folder (fewer files: faster cases)."""
    for p in sorted((root / folder).iterdir())[keep:]:
        p.unlink()


@pytest.fixture(scope="module")
def fast_tmp(tmp_path_factory):
    """A folder in RAM where there is one (the cases write thousands of small files), else tmp."""
    shm = Path("/dev/shm")
    if shm.is_dir() and os.access(shm, os.W_OK):
        folder = Path(tempfile.mkdtemp(prefix="hvio_fuzz_", dir=shm))
        yield folder
        shutil.rmtree(folder, ignore_errors=True)
    else:
        yield tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def asl(fast_tmp) -> FileFixture:
    rig = dataclasses.replace(stereo_rig(), pressure=PressureModel())
    imu, frames, pressure, gt = streams(rig, seconds=0.07, pressure_hz=50.0)
    root = fast_tmp / "asl" / "seq"
    with AslWriter(root, rig) as w:
        write_all(w, imu, frames, pressure, gt.subset(np.arange(6)))
        w.write_depth(0, frames[0].t_ns, np.full((40, 64), 2.5))
    fx = file_fixture(root, {".csv": "csv", ".yaml": "yaml", ".png": "png"})
    fx.read = lambda: read_fully(AslSequence(root))
    return fx


# ----------------------------------------------------------------------------- Kalibr, rig YAML


@pytest.fixture(scope="module")
def kalibr(fast_tmp) -> FileFixture:
    write_kalibr(fast_tmp / "kalibr", "site", stereo_rig())
    (fast_tmp / "kalibr" / "site_camera_calib.yaml").unlink()  # not read by anything
    fx = file_fixture(fast_tmp / "kalibr", {".yaml": "yaml"})

    def read():
        cams = read_camchain(fx.root / "site_imu_camera_calib.yaml")
        check_rig(Rig("kalibr", cams, read_imu_yaml(fx.root / "site_imu_noises.yaml")))

    fx.read = read
    return fx


@pytest.fixture(scope="module")
def rig_yaml(fast_tmp) -> FileFixture:
    write_rig(dataclasses.replace(stereo_rig(), pressure=PressureModel()), fast_tmp / "rig" / "rig.yaml")
    fx = file_fixture(fast_tmp / "rig", {".yaml": "yaml"})
    fx.read = lambda: check_rig(load_rig(fx.root / "rig.yaml"))
    return fx


# ----------------------------------------------------------------------------- AQUALOC raw archives


@pytest.fixture(scope="module")
def aqualoc_raw(fast_tmp) -> FileFixture:
    rig = mono_rig()
    imu, frames, pressure, _ = streams(rig, seconds=0.1, pressure_hz=40.0)
    top = fast_tmp / "Harbor_sites_sequences"
    write_kalibr(top / "harbor_calibration_files", "harbor", rig)
    write_aqualoc_raw(top / "harbor_sequence_2_raw_data", "harbor", 2, rig, imu, frames, pressure)
    write_colmap(top / "harbor_groundtruth_files" / "new_harbor_colmap_traj_sequence_02.txt", [0, 1])
    fx = file_fixture(top, {".csv": "csv", ".yaml": "yaml", ".png": "png", ".txt": "txt"})
    fx.read = lambda: read_fully(open_sequence(top / "harbor_sequence_2_raw_data"))
    return fx


# ----------------------------------------------------------------------------- ROS 1 bags, MCAP


class Capture:
    """A container that keeps what a RosWriter writes: (topic, msgtype, bytes, log time) records."""

    path = Path("<capture>")

    def __init__(self, ros_version: int, has_metadata: bool) -> None:
        self.ros_version, self.has_metadata = ros_version, has_metadata
        self.records: list[tuple[str, str, bytes, int]] = []
        self.metadata: dict[str, dict[str, str]] = {}

    def write_raw(self, topic: str, msgtype: str, data: bytes, t_ns: int) -> None:
        self.records.append((topic, msgtype, data, t_ns))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self.metadata[name] = dict(data)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def write_container(path: Path, kind: str, records, metadata) -> None:
    """kind: 'bag' (ROS 1 bag), 'mcap2' (ROS 2 CDR) or 'mcap1' (ROS 1 in MCAP), uncompressed."""
    if kind == "bag":
        from hybrid_vio.io.rosbag1_io import Bag1Writer

        w = Bag1Writer(path, overwrite=True)
    else:
        from hybrid_vio.io.mcap_io import McapWriter

        w = McapWriter(path, ros_version=int(kind[-1]), overwrite=True, compression="none")
    for topic, msgtype, data, t in records:
        w.write_raw(topic, msgtype, data, t)
    for name, data in metadata.items():
        w.add_metadata(name, data)
    w.close()


_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -1.0, 1e30, 1e-30, 5e4, 2.0e7)
_INTS = (0, 1, 7, 32, 40, 63, 64, 65, 100, 2**31 - 1, 2**32 - 1, -1)
_STRS = (
    "",
    "mono16",
    "rgb8",
    "bgr8",
    "8UC3",
    "16UC1",
    "jpeg",
    "png",
    "yuv422",
    "xyz",
    "equidistant",
    "rational_polynomial",
    "plumb_bob",
    "\u00e9",
)


def _leaves(obj, path=()):
    """(attribute path, value) of every scalar, string and array field of a ROS message."""
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            yield from _leaves(v, path + (f.name,))
        else:
            yield path + (f.name,), v


def _replaced(value, choice: int):
    if isinstance(value, np.ndarray):
        if choice % 4 == 0 or value.size == 0:
            return value[: value.size // 2]
        out = value.copy()
        out[choice % out.size] = math.nan if out.dtype.kind == "f" else 255 if out.dtype == np.uint8 else 0
        return out if choice % 4 < 3 else value[:0]
    if isinstance(value, bool):
        return not value
    if isinstance(value, float):
        return _FLOATS[choice % len(_FLOATS)]
    if isinstance(value, int):
        pick = _INTS[choice % len(_INTS)]
        return value + (1 if choice % 2 else -1) if choice % 3 == 0 else pick
    return _STRS[choice % len(_STRS)]


def mutate_message(raw: bytes, msgtype: str, ros_version: int, m) -> bytes:
    """One field of the message set to a bad value (re-encoded), or the std_msgs/String (an
    embedded layout) edited as YAML; where the value cannot be encoded, the bytes stay."""
    codec = rm.Codec(ros_version)
    try:
        msg = codec.decode(raw, msgtype, "fixture")
    except HvioError:  # an earlier edit of this case broke the bytes already
        return raw
    if msgtype == rm.STRING:
        msg.data = mutate_yaml(msg.data.encode(), m[2]).decode("utf-8", "replace")
        return codec.encode(msg, msgtype)
    leaves = list(_leaves(msg))
    path, value = leaves[_pos(leaves, m[1])]
    parent = msg
    for name in path[:-1]:
        parent = getattr(parent, name)
    setattr(parent, path[-1], _replaced(value, m[3]))
    try:
        return codec.encode(msg, msgtype)
    except Exception:  # noqa: BLE001 - a value its type cannot hold (a negative uint32): the case tests nothing
        return raw


RECORD_EDIT = st.one_of(
    st.tuples(st.just("field"), _FRAC, _FRAC, YAML_MUTATION, st.integers(0, 1000)),
    st.tuples(st.just("raw"), _FRAC, BYTE_MUTATION),
    st.tuples(st.just("swap"), _FRAC),
    st.tuples(st.just("repeat"), _FRAC),
    st.tuples(st.just("drop"), _FRAC),
    st.tuples(st.just("meta"), YAML_MUTATION),
    st.tuples(st.just("file"), BYTE_MUTATION),
    st.tuples(st.just("image"), _FRAC, st.integers(1, 80), st.integers(1, 60)),  # valid, of another size
)


def resized_image(raw: bytes, msgtype: str, ros_version: int, width: int, height: int) -> bytes:
    """An image message holding a valid grey image of width x height (PNG or raw mono8)."""
    codec = rm.Codec(ros_version)
    try:
        msg = codec.decode(raw, msgtype, "fixture")
    except HvioError:  # an earlier edit of this case broke the bytes already
        return raw
    img = np.full((height, width), 9, np.uint8)
    if msgtype == rm.COMPRESSED:
        msg.data = np.frombuffer(_png(img), np.uint8)
    else:
        msg.width, msg.height, msg.step, msg.encoding, msg.data = width, height, width, "mono8", img.reshape(-1)
    return codec.encode(msg, msgtype)


def edit_records(records: list, metadata: dict, ros_version: int, e) -> None:
    kind = e[0]
    if kind == "meta":
        for data in metadata.values():
            if "layout" in data:
                data["layout"] = mutate_yaml(data["layout"].encode(), e[1]).decode("utf-8", "replace")
        return
    k = _pos(records, e[1])
    topic, msgtype, raw, t = records[k]
    if kind == "field":
        records[k] = (topic, msgtype, mutate_message(raw, msgtype, ros_version, (None, e[2], e[3], e[4])), t)
    elif kind == "raw":
        records[k] = (topic, msgtype, mutate_bytes(raw, e[2]), t)
    elif kind == "swap":  # the payloads of two messages of one topic: stamps go back
        nxt = next((j for j in range(k + 1, len(records)) if records[j][0] == topic), None)
        if nxt is not None:
            records[k], records[nxt] = (topic, msgtype, records[nxt][2], t), (topic, msgtype, raw, records[nxt][3])
    elif kind == "image":
        images = [j for j, r in enumerate(records) if r[1] in (rm.IMAGE, rm.COMPRESSED)]
        j = images[_pos(images, e[1])]
        records[j] = (records[j][0], records[j][1], resized_image(records[j][2], records[j][1], ros_version, e[2], e[3]), records[j][3])
    elif kind == "repeat":
        records.insert(k + 1, records[k])
    elif kind == "drop":
        del records[k]


class ContainerFixture:
    """A recording held as records (written anew for each case) plus side files (calibration,
    ground truth, a topic map) under root, mutated like FileFixture's."""

    def __init__(self, root: Path, name: str, kind: str, capture: Capture, side_kinds: dict[str, str] | None = None):
        self.root, self.path, self.kind, self.capture = root, root / name, kind, capture
        side = file_fixture(root, {".yaml": "yaml", ".txt": "txt"}) if side_kinds is None else None
        self.side_kinds = side.kinds if side else {}
        self.side_originals = side.originals if side else {}
        edits = [RECORD_EDIT.map(lambda e: ("rec", e))]
        if self.side_kinds:
            edits.append(file_cases(self.side_kinds, 1).map(lambda es: ("side", es[0])))
        self.cases = st.lists(st.one_of(*edits), min_size=1, max_size=2)

    def __repr__(self) -> str:
        return f"ContainerFixture({self.path})"

    def check(self, edits, read, names: tuple[str, ...] = ()) -> str:
        records, metadata = list(self.capture.records), {k: dict(v) for k, v in self.capture.metadata.items()}
        for where, e in edits:
            if where == "rec" and e[0] != "file":
                edit_records(records, metadata, self.capture.ros_version, e)
        write_container(self.path, self.kind, records, metadata)
        for where, e in edits:
            if where == "rec" and e[0] == "file":
                self.path.write_bytes(mutate_bytes(self.path.read_bytes(), e[1]))
        side = [e for where, e in edits if where == "side"]
        with mutated(self.root, self.side_originals, self.side_kinds, side):
            return typed_or_clean(read, (str(self.root), *names))


def captured(
    rig: Rig, ros_version: int, has_metadata: bool, topic_map=None, write_rig: bool = True, seconds: float = 0.07, gt: bool = True
) -> Capture:
    from hybrid_vio.io.ros_writer import RosWriter

    imu, frames, pressure, traj = streams(rig, seconds=seconds, imu_hz=200.0, pressure_hz=50.0)
    cap = Capture(ros_version, has_metadata)
    with RosWriter(cap, rig, topic_map, write_rig) as w:
        write_all(w, imu, frames, pressure, traj.subset(np.arange(6)) if gt else None)
    return cap


def container_fixture(folder: Path, name: str, kind: str, **kw) -> ContainerFixture:
    folder.mkdir(parents=True)
    cap = captured(dataclasses.replace(stereo_rig(), pressure=PressureModel()), 1 if kind != "mcap2" else 2, kind != "bag", **kw)
    fx = ContainerFixture(folder, name, kind, cap, side_kinds={})
    fx.read = lambda: read_fully(open_sequence(fx.path))
    return fx


@pytest.fixture(scope="module")
def mcap2(fast_tmp) -> ContainerFixture:
    return container_fixture(fast_tmp / "mcap2", "dive.mcap", "mcap2")


@pytest.fixture(scope="module")
def mcap1(fast_tmp) -> ContainerFixture:
    return container_fixture(fast_tmp / "mcap1", "dive.mcap", "mcap1")


@pytest.fixture(scope="module")
def bag(fast_tmp) -> ContainerFixture:
    return container_fixture(fast_tmp / "bag", "dive.bag", "bag")


@pytest.fixture(scope="module")
def haud_bag(fast_tmp) -> ContainerFixture:
    """A HAUD-layout bag without an embedded rig: the rig comes from camera_info and the topic
    map (a copy of configs/datasets/haud.yaml, mutated too)."""
    from hybrid_vio.io.topic_map import DATASETS_DIR, load_topic_map

    folder = fast_tmp / "haud"
    folder.mkdir()
    shutil.copy(DATASETS_DIR / "haud.yaml", folder / "topics.yaml")
    rig = stereo_rig()
    cap = captured(rig, 1, False, load_topic_map("haud"), write_rig=False)
    fx = ContainerFixture(folder, "pool.bag", "bag", cap)
    fx.read = lambda: read_fully(open_sequence(fx.path, topic_map=folder / "topics.yaml"))
    return fx


@pytest.fixture(scope="module")
def aqualoc_bag(fast_tmp) -> ContainerFixture:
    """An AQUALOC bag in its site folder: Kalibr files and COLMAP ground truth beside it."""
    from hybrid_vio.io.topic_map import load_topic_map

    site = fast_tmp / "Harbor_sites_sequences"
    rig = mono_rig()
    write_kalibr(site / "harbor_calibration_files", "harbor", rig)
    (site / "harbor_calibration_files" / "harbor_camera_calib.yaml").unlink()  # not read by anything
    write_colmap(site / "harbor_groundtruth_files" / "new_harbor_colmap_traj_sequence_01.txt", [1, 0])
    cap = captured(rig, 1, False, load_topic_map("aqualoc"), write_rig=False, seconds=0.12, gt=False)
    fx = ContainerFixture(site, "harbor_sequence_01.bag", "bag", cap)
    fx.read = lambda: read_fully(open_sequence(fx.path))
    return fx


# ----------------------------------------------------------------------------- the tests

# reader fixture -> cases per run (~2-4 ms a case on one core)
# (the ROS 1 bag reader gets bag + haud_bag + aqualoc_bag, the MCAP reader mcap2 + mcap1)
READERS = {
    "asl": 3000,
    "aqualoc_raw": 2000,
    "kalibr": 2000,
    "rig_yaml": 2000,
    "mcap2": 1300,
    "mcap1": 700,
    "bag": 1000,
    "haud_bag": 1000,
    "aqualoc_bag": 1000,
}


@pytest.mark.parametrize("reader", READERS)
def test_unmutated_fixture_reads_cleanly(reader, request):
    """Else every case would end in an error and the property would test little."""
    fixture = request.getfixturevalue(reader)
    assert fixture.check([], fixture.read) == "clean"


@pytest.mark.parametrize("reader", READERS)
def test_reader_ends_clean_or_in_a_typed_error(reader, request):
    outcomes = run_property(request.getfixturevalue(reader), READERS[reader])
    total = sum(outcomes.values())
    print(f"{reader}: {dict(outcomes)}")
    # both kinds of ending, often: mutations that all break the file (or none) test little
    assert min(outcomes["clean"], outcomes["error"]) >= 0.05 * total, outcomes


def convert_and_read_back(open_seq, out_dir: Path, to: str) -> None:
    """Converts the (mutated) recording; a failed conversion must leave out_dir empty (the
    writers build under a temporary name), a finished one must read back in full."""
    from hybrid_vio.io.convert import convert

    dst = out_dir / ("x" if to == "asl" else f"x.{to}")
    try:
        seq = open_seq()
        n = sum(1 for _ in seq.iter_encoded())
        convert(seq, dst, to)
    except HvioError:
        left = sorted(p.name for p in out_dir.iterdir())
        assert not left, f"a failed conversion left {left} in {out_dir}"
        raise
    try:
        read_fully(open_sequence(dst))
        assert sum(1 for _ in open_sequence(dst).iter_encoded()) == n
    finally:
        shutil.rmtree(dst) if dst.is_dir() else dst.unlink()


@pytest.mark.parametrize("reader,to", [("asl", "mcap"), ("aqualoc_bag", "asl"), ("mcap2", "bag")])
def test_conversion_of_bad_input_leaves_nothing_half_written(reader, to, request, fast_tmp):
    fixture = request.getfixturevalue(reader)
    out_dir = fast_tmp / f"out_{reader}_{to}"
    out_dir.mkdir()
    path = fixture.path if hasattr(fixture, "path") else fixture.root
    outcomes = run_property(
        fixture, 150, names=(str(out_dir),), read=lambda: convert_and_read_back(lambda: open_sequence(path), out_dir, to)
    )
    assert min(outcomes["clean"], outcomes["error"]) > 0, outcomes


# ----------------------------------------------------------------------------- the tests catch regressions


class BareError(ValueError):
    """Stands in for the bare exception a regression would raise instead of the typed error."""


# (module, its typed error, a fixture whose cases reach that module's raise statements)
MUTANTS = [
    ("hybrid_vio.io.asl", "InputError", "asl"),
    ("hybrid_vio.io.aqualoc", "InputError", "aqualoc_raw"),
    ("hybrid_vio.io.kalibr", "InputError", "kalibr"),
    ("hybrid_vio.io.rig_yaml", "ConfigError", "rig_yaml"),
    ("hybrid_vio.io.ros_msgs", "InputError", "mcap2"),
    ("hybrid_vio.io.mcap_io", "InputError", "mcap1"),
    ("hybrid_vio.io.rosbag1_io", "InputError", "bag"),
    ("hybrid_vio.io.ros_sequence", "InputError", "haud_bag"),
]


@pytest.mark.parametrize("module,error,reader", MUTANTS)
def test_a_reader_raising_a_bare_exception_fails_the_property(module, error, reader, request, monkeypatch):
    """Issue #16 acceptance: turn one reader's typed error into a bare exception and the
    property fails on it (no shrinking: the first failing case is enough)."""
    fixture = request.getfixturevalue(reader)
    mod = importlib.import_module(module)
    assert getattr(mod, error) in (InputError, ConfigError)
    monkeypatch.setattr(mod, error, BareError)
    # It stops at the first case that reaches a raise; ros_sequence's sit behind the bag
    # reader's own checks, and 200-400 cases did not always reach them (the cases change
    # with the test's source, hypothesis' derandomised seed): room enough.
    with pytest.raises(BareError):
        run_property(fixture, 2000, shrink=False)


def test_a_nan_let_through_fails_the_property(asl, monkeypatch):
    import hybrid_vio.io.asl as asl_module

    strict = asl_module._floats

    def lenient(cells, path, line_no, names):  # the finiteness check forgotten
        try:
            return [float(c) for c in cells]
        except ValueError:
            return strict(cells, path, line_no, names)

    monkeypatch.setattr(asl_module, "_floats", lenient)
    with pytest.raises(AssertionError, match=r"nan|inf"):
        run_property(asl, 400, shrink=False)


def test_a_hanging_read_fails_the_property(asl, monkeypatch):
    def forever(self):
        while True:
            yield from ()

    monkeypatch.setattr(AslSequence, "_read_imu", forever)
    monkeypatch.setattr(sys.modules[__name__], "HANG_S", 0.2)
    with pytest.raises(ReadHang):
        run_property(asl, 5, shrink=False)
