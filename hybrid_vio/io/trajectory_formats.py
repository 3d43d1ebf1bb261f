"""Trajectory files: read TUM, EuRoC/ASL ground truth, AQUALOC ground truth and KITTI poses;
write TUM. Every reader checks what it reads and names the file and line of a bad value.

| format  | file                                                | stamps            | tracked frame |
|---------|-----------------------------------------------------|-------------------|---------------|
| tum     | ``t[s] tx ty tz qx qy qz qw`` per line, ``#`` notes | seconds (decimal) | as stated     |
| euroc   | ``state_groundtruth_estimate0/data.csv``:           | ns                | b (IMU)       |
|         | ``t[ns], px, py, pz, qw, qx, qy, qz[, v, bg, ba]``  |                   |               |
| aqualoc | COLMAP ``img_number tx ty tz qx qy qz qw`` (T_w_c)  | image csv t_ns    | c0 (camera)   |
|         | joined by row with the image csv ``t_ns,filename``   |                   |               |
| kitti   | 12 numbers per line, row-major 3x4 ``T_w_c``,       | times file, s     | c0 (camera)   |
|         | one stamp per line in a separate times file         |                   |               |

Files are read as peers read them: a UTF-8 byte-order mark is skipped (as evo does), comment
lines (``#``, ``%``) and a header line are skipped, and a repeated stamp is kept with a note
(:mod:`hybrid_vio.trajectory`); a stamp that goes back is refused (evo's maintainer calls such
files broken: an RPE pair across the step would be meaningless).

Seconds are parsed as decimal text, so ``1403715273.262140000`` is exactly 1403715273262140000
ns (a float64 holds only ~256 ns at that magnitude).
"""

from __future__ import annotations

import os
import re
from decimal import ROUND_HALF_EVEN, Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.trajectory import Trajectory

FORMATS = ("auto", "tum", "euroc", "aqualoc", "kitti")
ASL_GT_RELPATH = Path("mav0") / "state_groundtruth_estimate0" / "data.csv"
QUAT_NORM_TOL = 1e-3  # the value type's own tolerance (quaternions printed with ~6 digits pass)


_PLAIN_DECIMAL = re.compile(r"(-?)(\d+)(?:\.(\d{0,9}))?")


def _seconds_to_ns(token: str, where: str) -> int:
    m = _PLAIN_DECIMAL.fullmatch(token)
    if m and len(m.group(2)) <= 10:  # the common case, in integer arithmetic: '1403715273.262140000'
        ns = int(m.group(2)) * 1_000_000_000 + int((m.group(3) or "").ljust(9, "0"))
        return -ns if m.group(1) else ns
    try:
        d = Decimal(token)
    except InvalidOperation:
        raise InputError(f"{where}: timestamp '{token}' is not a number") from None
    if not d.is_finite():
        raise InputError(f"{where}: timestamp '{token}' is not finite")
    ns = int((d * 1_000_000_000).to_integral_value(rounding=ROUND_HALF_EVEN))
    if abs(ns) >= 2**63:
        raise InputError(
            f"{where}: timestamp {token} s is beyond the int64 nanosecond range (292 years): it looks "
            "like nanoseconds, but this format stores seconds"
        )
    return ns


def _read_rows(path: Path, sep: str | None, comment: str = "#") -> list[tuple[int, list[str]]]:
    """(line number, fields) of each data line; a first line of non-numbers counts as a header."""
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    rows = []
    with open(path, encoding="utf-8-sig", errors="replace") as f:
        for lineno, line in enumerate(f, start=1):
            s = line.strip()
            if not s or s.startswith(comment) or s.startswith("%"):
                continue
            # whitespace formats also take commas (some tools write TUM as CSV)
            fields = [x.strip() for x in (s.split(sep) if sep else s.replace(",", " ").split())]
            if not rows and not _is_number(fields[0]):
                continue  # a header line without '#'
            rows.append((lineno, fields))
    if not rows:
        raise InputError(f"{path}: no data lines")
    return rows


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _floats(rows, cols: slice, path: Path, what: str) -> np.ndarray:
    try:  # fast path; on failure, find the bad line
        return np.array([f[cols] for _, f in rows], dtype=np.float64).reshape(len(rows), cols.stop - cols.start)
    except ValueError:
        pass
    out = np.empty((len(rows), cols.stop - cols.start))
    for k, (lineno, fields) in enumerate(rows):
        try:
            out[k] = [float(x) for x in fields[cols]]
        except ValueError:
            raise InputError(f"{path}: line {lineno}: {what} {fields[cols]} are not all numbers") from None
    return out


def _check_columns(rows, allowed: tuple[int, ...], path: Path, layout: str, at_least: bool = False) -> None:
    """Each row has one of ``allowed`` field counts (or at least the smallest, if ``at_least``)."""
    for lineno, fields in rows:
        n = len(fields)
        if not (n >= min(allowed) if at_least else n in allowed):
            want = f"at least {min(allowed)}" if at_least else " or ".join(map(str, allowed))
            raise InputError(f"{path}: line {lineno}: expected {want} columns ({layout}), got {n}")


def _validated(
    t_ns: np.ndarray, p: np.ndarray, q_xyzw: np.ndarray, lines: list[int], path: Path, frame: str, v: np.ndarray | None = None
) -> Trajectory:
    """Checks with line numbers (finite, unit quaternions, increasing stamps), then the value."""
    finite = np.isfinite(p).all(1) & np.isfinite(q_xyzw).all(1)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise InputError(f"{path}: line {lines[k]}: pose is not finite (p = {p[k].tolist()}, q = {q_xyzw[k].tolist()})")
    norms = np.linalg.norm(q_xyzw, axis=1)
    bad = np.abs(norms - 1.0) > QUAT_NORM_TOL
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{path}: line {lines[k]}: quaternion {q_xyzw[k].tolist()} has norm {norms[k]:.6f}, "
            f"not 1 (tolerance {QUAT_NORM_TOL}); {int(bad.sum())} such lines"
        )
    dt = np.diff(t_ns)
    if (dt < 0).any():
        k = int(np.flatnonzero(dt < 0)[0]) + 1
        raise InputError(
            f"{path}: line {lines[k]}: timestamp goes back ({_seconds(t_ns[k - 1])} s on line "
            f"{lines[k - 1]}, then {_seconds(t_ns[k])} s); the file must be sorted by time"
        )
    notes = (_repeats_note(t_ns, lines, path),) if (dt == 0).any() else ()
    return Trajectory(t_ns, p, q_xyzw, frame=frame, source=str(path), v_w=v, repeated_stamps_ok=bool(notes), notes=notes)


def _seconds(t_ns) -> str:
    """Exact decimal seconds of an int ns stamp (a float64 product prints ~100 ns of noise)."""
    sec, frac = divmod(abs(int(t_ns)), 1_000_000_000)
    return f"{'-' if t_ns < 0 else ''}{sec}.{frac:09d}"


def _repeats_note(t_ns: np.ndarray, lines: list[int], path: Path) -> str:
    """Public ground truths repeat a stamp now and then (TUM fr2_desk): kept, as evo keeps it."""
    rep = np.flatnonzero(np.diff(t_ns) == 0) + 1
    k = int(rep[0])
    return (
        f"{path}: line {lines[k]}: timestamp {_seconds(t_ns[k])} s repeats line {lines[k - 1]} "
        f"({rep.size} repeated stamp{'s' if rep.size != 1 else ''} in the file); every pose is kept, as evo "
        "keeps it, and a pose matched by time takes the nearest of them by evo's rule"
    )


def read_tum(path: str | os.PathLike, frame: str = "b") -> Trajectory:
    path = Path(path)
    rows = _read_rows(path, None)
    _check_columns(rows, (8,), path, "t tx ty tz qx qy qz qw")
    t_ns = np.array([_seconds_to_ns(f[0], f"{path}: line {ln}") for ln, f in rows], dtype=np.int64)
    vals = _floats(rows, slice(1, 8), path, "pose values")
    return _validated(t_ns, vals[:, :3], vals[:, 3:7], [ln for ln, _ in rows], path, frame)


def read_euroc_csv(path: str | os.PathLike) -> Trajectory:
    """EuRoC/ASL ground truth (or any ``t_ns, p, q_wxyz[, ...]`` CSV); accepts the ASL folder."""
    path = Path(path)
    if path.is_dir():
        path = asl_groundtruth_csv(path)
    rows = _read_rows(path, ",")
    _check_columns(rows, (8,), path, "t[ns], px, py, pz, qw, qx, qy, qz[, vx, vy, vz[, bg, ba]]", at_least=True)
    t_ns = np.empty(len(rows), dtype=np.int64)
    for k, (ln, f) in enumerate(rows):
        try:
            t_ns[k] = int(f[0])
        except ValueError:
            hint = " (it looks like seconds: a TUM-like file? use --est-format/--gt-format tum)" if _is_number(f[0]) else ""
            raise InputError(f"{path}: line {ln}: timestamp '{f[0]}' is not an integer (EuRoC stamps are ns){hint}") from None
    vals = _floats(rows, slice(1, 8), path, "pose values")
    q_xyzw = vals[:, [4, 5, 6, 3]]  # file order w, x, y, z
    v = _floats(rows, slice(8, 11), path, "velocity values") if all(len(f) >= 11 for _, f in rows) else None
    return _validated(t_ns, vals[:, :3], q_xyzw, [ln for ln, _ in rows], path, "b", v)


def asl_groundtruth_csv(folder: str | os.PathLike) -> Path:
    """The ground-truth CSV of an ASL sequence folder (``<seq>/`` or ``<seq>/mav0/``)."""
    folder = Path(folder)
    for cand in (folder / ASL_GT_RELPATH, folder / ASL_GT_RELPATH.relative_to("mav0")):
        if cand.is_file():
            return cand
    raise InputError(f"{folder}: a folder given as a trajectory must be an ASL sequence holding {ASL_GT_RELPATH} (not found)")


def read_image_stamps(path: str | os.PathLike) -> np.ndarray:
    """int64 stamps of an image csv ``t_ns,filename`` (AQUALOC, ASL), in row order."""
    path = Path(path)
    rows = _read_rows(path, ",")
    stamps = np.empty(len(rows), dtype=np.int64)
    for k, (ln, f) in enumerate(rows):
        if len(f) < 2:
            raise InputError(f"{path}: line {ln}: expected 't_ns,filename', got {','.join(f)}")
        try:
            stamps[k] = int(f[0])
        except ValueError:
            raise InputError(f"{path}: line {ln}: timestamp '{f[0]}' is not an integer (ns)") from None
    return stamps


def read_aqualoc_colmap(path: str | os.PathLike, images_csv: str | os.PathLike | None, index_base: int = 0) -> Trajectory:
    """AQUALOC ground truth: COLMAP poses T_w_c by image number, stamped from the image csv.

    ``img_number`` n is row ``n - index_base`` of the image csv (0-based rows by default, the
    AQUALOC numbering); lines may come in any order (COLMAP's), they are sorted by image.
    """
    path = Path(path)
    if images_csv is None:
        raise InputError(
            f"{path}: AQUALOC ground truth is indexed by image number; give the image csv (t_ns,filename) with --gt-images / --est-images"
        )
    return colmap_poses_at_images(path, read_image_stamps(images_csv), str(images_csv), index_base)


def colmap_poses_at_rate(path: str | os.PathLike, rate_hz: float, index_base: int = 0) -> Trajectory:
    """AQUALOC-style ground truth without its image list: image n at (n - index_base) / rate_hz s
    (a recording at a constant camera rate, e.g. as the simulator's recorded path)."""
    numbers = [int(float(f[0])) - index_base for _, f in _read_rows(Path(path), None) if _is_number(f[0])]
    n = max(max(numbers, default=-1) + 1, 0)
    stamps = np.round(np.arange(n) * 1e9 / rate_hz).astype(np.int64)
    return colmap_poses_at_images(path, stamps, f"{n} images at {rate_hz:g} Hz", index_base)


def colmap_poses_at_images(path: str | os.PathLike, stamps: np.ndarray, stamps_source: str, index_base: int = 0) -> Trajectory:
    """The join behind AQUALOC ground truth: line ``img_number tx ty tz qx qy qz qw`` gets the
    stamp of image ``img_number - index_base`` in ``stamps`` (from ``stamps_source``: a csv or
    a bag topic, named in errors)."""
    path = Path(path)
    rows = _read_rows(path, None)
    _check_columns(rows, (8,), path, "img_number tx ty tz qx qy qz qw")
    idx = np.empty(len(rows), dtype=np.int64)
    for k, (ln, f) in enumerate(rows):
        try:
            idx[k] = int(float(f[0])) - index_base
        except ValueError:
            raise InputError(f"{path}: line {ln}: image number '{f[0]}' is not a number") from None
        if not 0 <= idx[k] < stamps.size:
            raise InputError(
                f"{path}: line {ln}: column 'img_number' value {f[0]} points past the last image "
                f"({stamps.size} images in {stamps_source}, numbers {index_base}.."
                f"{stamps.size - 1 + index_base})"
            )
    order = np.argsort(idx, kind="stable")  # COLMAP lists images in its own order
    dup = np.flatnonzero(np.diff(idx[order]) == 0)
    if dup.size:
        ln = rows[order[dup[0] + 1]][0]
        raise InputError(f"{path}: line {ln}: image number {idx[order[dup[0]]] + index_base} appears twice")
    vals = _floats(rows, slice(1, 8), path, "pose values")[order]
    lines = [rows[k][0] for k in order]
    return _validated(np.asarray(stamps, dtype=np.int64)[idx[order]], vals[:, :3], vals[:, 3:7], lines, path, "c0")


def read_kitti(path: str | os.PathLike, times: str | os.PathLike) -> Trajectory:
    """KITTI odometry poses (3x4 row-major T_w_c per line) with a times file (s per line)."""
    from scipy.spatial.transform import Rotation

    path = Path(path)
    if times is None:
        raise InputError(f"{path}: KITTI poses carry no stamps; give the sequence's times.txt with --gt-times / --est-times")
    times = Path(times)
    rows = _read_rows(path, None)
    _check_columns(rows, (12,), path, "r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz")
    trows = _read_rows(times, None)
    if len(trows) != len(rows):
        raise InputError(f"{times}: {len(trows)} stamps for {len(rows)} poses in {path}")
    t_ns = np.array([_seconds_to_ns(f[0], f"{times}: line {ln}") for ln, f in trows], dtype=np.int64)
    M = _floats(rows, slice(0, 12), path, "matrix values").reshape(-1, 3, 4)
    lines = [ln for ln, _ in rows]
    if not np.isfinite(M).all():
        k = int(np.flatnonzero(~np.isfinite(M).all((1, 2)))[0])
        raise InputError(f"{path}: line {lines[k]}: pose is not finite")
    R = M[:, :, :3]
    orth = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    if (orth > 1e-3).any() or (np.linalg.det(R) < 0).any():
        k = int(np.flatnonzero((orth > 1e-3) | (np.linalg.det(R) < 0))[0])
        raise InputError(f"{path}: line {lines[k]}: the 3x3 part is not a rotation (|R^T R - I| = {orth[k]:.2e})")
    q = Rotation.from_matrix(R).as_quat()
    # stamps come from the times file: a stamp that goes back is reported at its line there
    dt = np.diff(t_ns)
    if (dt < 0).any():
        k = int(np.flatnonzero(dt < 0)[0]) + 1
        raise InputError(f"{times}: line {trows[k][0]}: stamp goes back ({_seconds(t_ns[k - 1])} s then {_seconds(t_ns[k])} s)")
    return _validated(t_ns, M[:, :, 3], q, lines, path, "c0")


def detect_format(path: str | os.PathLike) -> str:
    """Guess a file's format from its name and first data line (never 'aqualoc' by content alone
    unless the name says colmap: its lines look like TUM lines)."""
    path = Path(path)
    if path.is_dir():
        asl_groundtruth_csv(path)
        return "euroc"
    if "colmap" in path.name.lower():
        return "aqualoc"
    lineno, line = _first_data_line(path)
    if "," in line:  # EuRoC CSV stamps are integer ns; a decimal stamp is a TUM file written as CSV
        first = line.split(",")[0].strip()
        return "tum" if re.fullmatch(r"-?\d+", first) is None and len(line.split(",")) == 8 else "euroc"
    n = len(line.split())
    if n == 8:
        return "tum"
    if n == 12:
        return "kitti"
    raise InputError(
        f"{path}: cannot tell the format from line {lineno} ({n} fields); "
        f"name it with --gt-format / --est-format ({', '.join(FORMATS[1:])})"
    )


def _first_data_line(path: Path) -> tuple[int, str]:
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    with open(path, encoding="utf-8-sig", errors="replace") as f:
        for lineno, line in enumerate(f, start=1):
            s = line.strip()
            if s and not s.startswith(("#", "%")) and _is_number(re.split(r"[,\s]+", s)[0]):
                return lineno, s
    raise InputError(f"{path}: no data lines")


def read_trajectory(
    path: str | os.PathLike,
    fmt: str = "auto",
    *,
    times: str | os.PathLike | None = None,
    images: str | os.PathLike | None = None,
    frame: str = "b",
) -> Trajectory:
    """Any supported trajectory file (or ASL folder); ``frame`` is the TUM file's tracked frame."""
    if fmt not in FORMATS:
        raise InputError(f"unknown trajectory format '{fmt}' (choose one of {', '.join(FORMATS)})")
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or folder")
    if fmt == "auto":
        fmt = detect_format(path)
    if fmt == "tum":
        return read_tum(path, frame)
    if fmt == "euroc":
        return read_euroc_csv(path)
    if fmt == "aqualoc":
        return read_aqualoc_colmap(path, images)
    return read_kitti(path, times)


def format_tum(traj: Trajectory) -> str:
    lines = ["# timestamp[s] tx ty tz qx qy qz qw"]
    for t, p, q in zip(traj.t_ns.tolist(), traj.p_w, traj.q_w_xyzw):
        lines.append(f"{_seconds(t)} {p[0]:.9f} {p[1]:.9f} {p[2]:.9f} {q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}")
    return "\n".join(lines) + "\n"


def write_tum(path: str | os.PathLike, traj: Trajectory) -> None:
    """Write TUM atomically (temporary file in the same folder, then os.replace)."""
    from hybrid_vio.io.atomic import write_text_atomic

    write_text_atomic(path, format_tum(traj))
