"""The report's loop-closure section (issue #19, docs/loop_closure.md) from run.json's ``loop``."""

from __future__ import annotations

from dataclasses import dataclass

from hybrid_vio.report.results import NotRun

COUNTS = ("nodes", "queries", "candidates", "verified", "accepted", "refused", "optimisations", "failed_optimisations")


@dataclass(frozen=True)
class LoopResult:
    counts: tuple[tuple[str, int], ...]  # summed over the run's segments, in COUNTS order
    segments: int
    thread_cpu_s: float
    corrected_trajectory: bool  # trajectory_optimised.tum was written


def loops_stage(run_info: dict, run_dir) -> LoopResult | NotRun:
    loop = run_info.get("loop") or {}
    if not loop.get("enabled"):
        note = loop.get("note", "")
        return NotRun("loop closure was off for this run (loop.enabled in the config)" + (f": {note}" if note else "."))
    segs = loop.get("segments", [])
    counts = tuple((k, int(sum(int(s.get(k, 0)) for s in segs))) for k in COUNTS)
    return LoopResult(counts, len(segs), float(loop.get("thread_cpu_s", 0.0)), (run_dir / "trajectory_optimised.tum").is_file())
