"""A suite of runs: ``<root>/<method>/<sequence>/<run_k>/`` run folders (architecture.md) scored
against ground truth found under a ``--gt-root``. A run that failed is recorded, never raised.

Ground truth of sequence S, the first that exists under the ground-truth root:
``S/`` (an ASL folder with mav0/state_groundtruth_estimate0/data.csv), ``S.tum``, ``S.txt``
(TUM), ``S.csv`` (EuRoC CSV).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.eval.evaluate import EvalOptions, TrajectoryEvaluation, evaluate_trajectory
from hybrid_vio.io.trajectory_formats import read_trajectory
from hybrid_vio.trajectory import Trajectory

GT_CANDIDATES = ("{s}", "{s}.tum", "{s}.txt", "{s}.csv")
FAILED_STATUSES = {"failed", "failure", "error", "crashed", "aborted"}


@dataclass(frozen=True)
class RunFolder:
    method: str
    sequence: str
    run: str
    path: Path


def discover_runs(root: str | Path) -> list[RunFolder]:
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: not a folder (expected <root>/<method>/<sequence>/<run_k>/)")
    runs = []
    for m in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for s in sorted(p for p in m.iterdir() if p.is_dir() and not p.name.startswith(".")):
            if (s / "run.json").exists() or (s / "trajectory.tum").exists():
                runs.append(RunFolder(m.name, s.name, "run_0", s))  # a single run without run_k level
                continue
            for r in sorted(p for p in s.iterdir() if p.is_dir() and not p.name.startswith(".")):
                runs.append(RunFolder(m.name, s.name, r.name, r))
    if not runs:
        raise InputError(f"{root}: no run folders found (expected <root>/<method>/<sequence>/<run_k>/ holding trajectory.tum and run.json)")
    return runs


def find_groundtruth(gt_root: str | Path, sequence: str) -> Path:
    gt_root = Path(gt_root)
    tried = [gt_root / c.format(s=sequence) for c in GT_CANDIDATES]
    for p in tried:
        if p.exists():
            return p
    raise InputError(f"no ground truth for sequence '{sequence}': tried " + ", ".join(str(p) for p in tried))


def run_failure(run: RunFolder) -> str | None:
    """Why a run folder cannot be scored (None when it can)."""
    meta = run.path / "run.json"
    if meta.exists():
        try:
            info = json.loads(meta.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            return f"run.json unreadable ({exc})"
        if isinstance(info, dict):
            status = str(info.get("status", "")).lower()
            if status in FAILED_STATUSES or info.get("failed") is True or info.get("ok") is False:
                reason = info.get("error") or info.get("failure") or info.get("message") or status or "failed"
                return f"run.json says failed: {reason}"
    traj = run.path / "trajectory.tum"
    if not traj.is_file():
        return "no trajectory.tum"
    if traj.stat().st_size == 0:
        return "empty trajectory.tum"
    return None


def processing_rate(run: RunFolder) -> tuple[float, float]:
    """(frames per second, mean total ms per frame) from timing.csv; NaN where absent."""
    path = run.path / "timing.csv"
    if not path.is_file():
        return math.nan, math.nan
    try:
        lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
        header = [h.strip() for h in lines[0].lstrip("#").split(",")]
        col = header.index("total_ms")
        ms = np.array([float(ln.split(",")[col]) for ln in lines[1:] if not ln.startswith("#")])
    except (OSError, ValueError, IndexError):
        return math.nan, math.nan
    if ms.size == 0 or not np.isfinite(ms).all() or ms.mean() <= 0:
        return math.nan, math.nan
    return 1000.0 / float(ms.mean()), float(ms.mean())


@dataclass
class RunResult:
    run: RunFolder
    failure: str | None
    evaluation: TrajectoryEvaluation | None
    rate_hz: float
    frame_ms: float


@dataclass
class SuiteResult:
    options: EvalOptions
    root: Path
    gt_root: Path
    runs: list[RunResult]
    gt_paths: dict[str, str] = field(default_factory=dict)

    def methods(self) -> list[str]:
        return sorted({r.run.method for r in self.runs})

    def sequences(self) -> list[str]:
        return sorted({r.run.sequence for r in self.runs})

    def cell(self, method: str, sequence: str) -> list[RunResult]:
        return [r for r in self.runs if r.run.method == method and r.run.sequence == sequence]


def evaluate_suite(root: str | Path, gt_root: str | Path, options: EvalOptions, progress=None) -> SuiteResult:
    """``progress``: a callable that wraps the runs in a bar (hybrid_vio.progress.Reporter)."""
    runs = discover_runs(root)
    gts: dict[str, Trajectory] = {}
    gt_paths: dict[str, str] = {}
    for seq in sorted({r.sequence for r in runs}):
        p = find_groundtruth(gt_root, seq)
        gts[seq] = read_trajectory(p)  # bad ground truth is the user's input error: raise
        gt_paths[seq] = str(p)
    results = []
    for run in progress(runs, desc="score runs") if progress else runs:
        rate, ms = processing_rate(run)
        failure = run_failure(run)
        ev = None
        if failure is None:
            try:
                est = read_trajectory(run.path / "trajectory.tum", "tum")
                ev = evaluate_trajectory(gts[run.sequence], est, options, skip_empty_rpe=True)
            except InputError as exc:
                failure = f"not scorable: {exc}"
        results.append(RunResult(run, failure, ev, rate, ms))
    return SuiteResult(options, Path(root), Path(gt_root), results, gt_paths)
