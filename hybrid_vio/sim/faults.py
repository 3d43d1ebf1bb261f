"""Fault injection into an ASL recording: the ways real recordings go wrong (issue #17).

``inject(src, dst, fault)`` writes a copy of ``src`` (images linked, not copied) with one fault:
a clock jump on every sensor, a corrupted stamp, absurd IMU rows, an IMU gap, a camera whose
images are missing, a stream that ends early. The ground truth follows a clock jump, so the
faulted recording stays its own truth. ``segment_errors`` evaluates a run per segment (a
restart of the estimator after a jump starts a new world frame).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError

NS = 1_000_000_000
GT_CSV = "state_groundtruth_estimate0/data.csv"
FAULT_KINDS = (
    "clean",
    "clock_jump",
    "stamp_outlier",
    "imu_spikes",
    "imu_nan",
    "imu_gap",
    "cam0_missing",
    "cam1_short",
    "imu_short",
    "late_start",
)


@dataclass(frozen=True)
class Fault:
    kind: str  # one of FAULT_KINDS
    at_s: float = 10.0  # when, seconds after the first IMU row
    size: float = 0.0  # jump or gap length (s), number of rows, or stamp value (ns), by kind

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise InputError(f"fault kind '{self.kind}' is not one of {', '.join(FAULT_KINDS)}")

    def label(self) -> str:
        return {
            "clean": "clean",
            "clock_jump": f"clock jump +{self.size:g} s at {self.at_s:g} s (all sensors)",
            "stamp_outlier": f"one IMU stamp {self.size:.3g} ns at {self.at_s:g} s",
            "imu_spikes": f"{int(self.size)} IMU rows of 1e20-1e30 at {self.at_s:g} s",
            "imu_nan": f"{int(self.size)} IMU rows of NaN at {self.at_s:g} s",
            "imu_gap": f"IMU gap of {self.size:g} s at {self.at_s:g} s",
            "cam0_missing": "every cam0 image missing",
            "cam1_short": f"cam1 list ends at {self.at_s:g} s",
            "imu_short": f"IMU ends at {self.at_s:g} s",
            "late_start": f"the recording starts at {self.at_s:g} s (no fault: a start while moving)",
        }[self.kind]


def _rows(path: Path) -> tuple[list[str], list[list[str]]]:
    lines = path.read_text().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    return head, [ln.split(",") for ln in lines if ln and not ln.startswith("#")]


def _write(path: Path, head: list[str], rows: list[list[str]]) -> None:
    path.write_text("\n".join(head + [",".join(r) for r in rows]) + "\n")


def _copy_tree(src: Path, dst: Path) -> None:
    """CSV and YAML files copied, image folders linked (a fault never touches pixels)."""
    for p in src.rglob("*"):
        rel = p.relative_to(src)
        if p.is_dir() and p.name == "data" and p.parent.name.startswith(("cam", "depth")):
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            (dst / rel).symlink_to(p.resolve())
        elif p.is_file() and not any(part == "data" for part in rel.parts[:-1]):
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(p, dst / rel)


def _shift_from(path: Path, t_from: int, shift_ns: int) -> None:
    if not path.exists():
        return
    head, rows = _rows(path)
    for r in rows:
        if int(r[0]) >= t_from:
            r[0] = str(int(r[0]) + shift_ns)
    _write(path, head, rows)


def _imu_rows_at(rows: list[list[str]], t: int, n: int) -> range:
    i = next((k for k, r in enumerate(rows) if int(r[0]) >= t), len(rows))
    return range(i, min(i + n, len(rows)))


def _fault_imu(mav0: Path, fault: Fault, t_at: int) -> None:
    path = mav0 / "imu0" / "data.csv"
    head, rows = _rows(path)
    if fault.kind == "stamp_outlier":
        rows[_imu_rows_at(rows, t_at, 1)[0]][0] = str(int(fault.size))
    elif fault.kind in ("imu_spikes", "imu_nan"):
        for j, k in enumerate(_imu_rows_at(rows, t_at, int(fault.size))):
            value = "nan" if fault.kind == "imu_nan" else f"{10.0 ** (20 + 10 * j / max(1, fault.size - 1)):.3e}"
            rows[k][1 + j % 6] = value
    elif fault.kind == "imu_gap":
        t_end = t_at + int(fault.size * NS)
        rows = [r for r in rows if not t_at <= int(r[0]) < t_end]
    elif fault.kind == "imu_short":
        rows = [r for r in rows if int(r[0]) < t_at]
    _write(path, head, rows)


def _keep_between(mav0: Path, t_from: int, t_end: int) -> None:
    for csv in ["imu0/data.csv", "pressure0/data.csv", "cam0/data.csv", "cam1/data.csv", GT_CSV]:
        if (mav0 / csv).exists():
            head, rows = _rows(mav0 / csv)
            _write(mav0 / csv, head, [r for r in rows if t_from <= int(r[0]) <= t_end])


def inject(src: str | Path, dst: str | Path, fault: Fault, duration_s: float | None = None) -> Path:
    """Writes the faulted copy of ASL folder ``src`` to ``dst`` (which must not exist), of its
    first ``duration_s`` seconds (default: all)."""
    src, dst = Path(src), Path(dst)
    src_mav0 = src / "mav0" if (src / "mav0").is_dir() else src
    if not (src_mav0 / "imu0" / "data.csv").is_file():
        raise InputError(f"{src}: not an ASL folder (no mav0/imu0/data.csv)")
    if dst.exists():
        raise InputError(f"{dst}: exists; faults are written to a new folder")
    mav0 = dst / "mav0"
    _copy_tree(src_mav0, mav0)
    _, imu = _rows(mav0 / "imu0" / "data.csv")
    t0 = int(imu[0][0])
    if duration_s is not None:
        _keep_between(mav0, t0, t0 + int(duration_s * NS))
    t_at = t0 + int(fault.at_s * NS)
    if fault.kind == "clock_jump":
        for csv in ["imu0/data.csv", "pressure0/data.csv", "cam0/data.csv", "cam1/data.csv", GT_CSV]:
            _shift_from(mav0 / csv, t_at, int(fault.size * NS))
    elif fault.kind == "cam0_missing":
        head, rows = _rows(mav0 / "cam0" / "data.csv")
        _write(mav0 / "cam0" / "data.csv", head, [[r[0], "missing_" + r[1]] for r in rows])
    elif fault.kind == "cam1_short":
        head, rows = _rows(mav0 / "cam1" / "data.csv")
        _write(mav0 / "cam1" / "data.csv", head, [r for r in rows if int(r[0]) < t_at])
    elif fault.kind == "late_start":
        _keep_between(mav0, t_at, np.iinfo(np.int64).max)
    elif fault.kind != "clean":
        _fault_imu(mav0, fault, t_at)
    (dst / "fault.json").write_text(
        json.dumps({"kind": fault.kind, "at_s": fault.at_s, "size": fault.size, "label": fault.label(), "source": str(src)}, indent=2)
        + "\n"
    )
    return dst


@dataclass(frozen=True)
class SegmentError:
    index: int
    t_start_ns: int
    n_poses: int
    ate_rmse_m: float  # SE3-aligned within the segment
    path_m: float
    max_step_m: float  # largest position step between consecutive frames of the segment
    t_first_pose_ns: int = 0  # the segment's first and last states (0: none)
    t_last_pose_ns: int = 0


def _span_error(est, groundtruth, mask: np.ndarray, index: int, t_start_ns: int) -> SegmentError:
    from hybrid_vio.eval.evaluate import EvalOptions, evaluate_trajectory
    from hybrid_vio.trajectory import Trajectory

    if mask.sum() < 3:
        return SegmentError(index, t_start_ns, int(mask.sum()), float("nan"), 0.0, 0.0)
    part = Trajectory(est.t_ns[mask], est.p_w[mask], est.q_w_xyzw[mask], est.frame, f"{est.source}[segment {index}]")
    ev = evaluate_trajectory(groundtruth, part, EvalOptions(align="se3"), skip_empty_rpe=True)
    steps = np.linalg.norm(np.diff(part.p_w, axis=0), axis=1)
    return SegmentError(
        index,
        t_start_ns,
        int(mask.sum()),
        float(ev.ate.trans.rmse),
        ev.gt_path_length_m,
        float(steps.max()),
        int(part.t_ns[0]),
        int(part.t_ns[-1]),
    )


def segment_errors(run_dir: str | Path, groundtruth) -> list[SegmentError]:
    """ATE of each segment of a run (run.json's segments) against ``groundtruth`` (Trajectory)."""
    from hybrid_vio.io.trajectory_formats import read_tum

    run_dir = Path(run_dir)
    info = json.loads((run_dir / "run.json").read_text())
    est = read_tum(run_dir / "trajectory.tum")
    starts = [int(s["t_start_ns"]) for s in info.get("segments", [])] or [int(est.t_ns[0])]
    bounds = starts[1:] + [np.iinfo(np.int64).max]
    return [_span_error(est, groundtruth, (est.t_ns >= t0) & (est.t_ns < t1), k, t0) for k, (t0, t1) in enumerate(zip(starts, bounds))]


def span_error(run_dir: str | Path, groundtruth, t_from_ns: int, t_to_ns: int) -> SegmentError:
    """ATE of a run's states in [t_from_ns, t_to_ns], SE3-aligned on their own (the clean run on the
    span of a faulted run's segment)."""
    from hybrid_vio.io.trajectory_formats import read_tum

    est = read_tum(Path(run_dir) / "trajectory.tum")
    return _span_error(est, groundtruth, (est.t_ns >= t_from_ns) & (est.t_ns <= t_to_ns), 0, t_from_ns)


def original_stamp_ns(fault: Fault, t_ns: int, t_first_imu_ns: int) -> int:
    """The stamp a faulted recording's ``t_ns`` had before ``fault`` (undoes a clock jump)."""
    if fault.kind == "clock_jump" and t_ns >= t_first_imu_ns + int(fault.at_s * NS) + int(fault.size * NS):
        return t_ns - int(fault.size * NS)
    return t_ns
