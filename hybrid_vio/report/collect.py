"""Typed section results from what the other stages wrote: run.json, a trajectory evaluation."""

from __future__ import annotations

import math
from collections import Counter

from hybrid_vio.errors import InputError
from hybrid_vio.report.results import AccuracyResult, HealthResult


def _get(d: dict, path: str, source: str):
    node = d
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise InputError(f"{source}: field '{path}' is missing")
        node = node[key]
    return node


def _warnings(w) -> tuple[str, ...]:
    """run.json 'warnings': a list of lines, or a {kind: count or text} map."""
    if isinstance(w, dict):
        return tuple(f"{k}: {v}" for k, v in sorted(w.items()))
    return tuple(str(x) for x in (w or ()))


def health_from_run_json(info: dict, source: str = "run.json") -> HealthResult:
    """The run's health as the runtime judged it; a missing field is an InputError naming it."""

    def g(path: str):
        return _get(info, path, source)

    events = Counter(str(e.get("kind", "?")) for e in info.get("events", []) if isinstance(e, dict))
    return HealthResult(
        status=str(g("status")),
        reasons=tuple(str(r) for r in g("reasons")),
        frames=int(g("counts.frames")),
        keyframes=int(g("counts.keyframes")),
        initialised_frames=int(g("counts.initialised_frames")),
        reinitialisations=int(g("counts.reinitialisations")),
        segments=int(g("counts.segments")),
        gaps=int(g("failures.gaps")),
        divergences=int(g("failures.divergences")),
        visual_gap_s=float(g("health.visual_gap_s")),
        missing_images=int(g("counts.missing_images")),
        sequence_s=float(g("timing.sequence_s")),
        wall_s=float(g("timing.wall_s")),
        realtime_factor=float(g("timing.realtime_factor")),
        realtime_factor_cpu=float(g("timing.realtime_factor_cpu")),
        total_ms_median=float(g("timing.total_ms_median")),
        total_ms_p99=float(g("timing.total_ms_p99")),
        warnings=_warnings(info.get("warnings")),
        event_counts=tuple(events.most_common()),
    )


def accuracy_from_evaluation(ev) -> AccuracyResult:
    """The numbers of a :class:`~hybrid_vio.eval.evaluate.TrajectoryEvaluation` the report shows."""
    deg = 180.0 / math.pi

    def label(r) -> str:
        unit = "frame" if r.delta_unit == "frames" and r.delta == 1 else r.delta_unit
        return f"{r.delta:g} {unit}"

    rpe = tuple((label(r), r.trans.rmse, r.rot.rmse * deg) for r in ev.rpe)
    return AccuracyResult(
        ground_truth=ev.gt_source,
        alignment=ev.alignment.mode,
        matched_poses=len(ev.pair),
        path_length_m=ev.gt_path_length_m,
        ate_rmse_m=ev.ate.trans.rmse,
        ate_mean_m=ev.ate.trans.mean,
        ate_max_m=ev.ate.trans.max,
        ate_percent_of_path=ev.ate_percent_of_path,
        ate_rot_rmse_deg=ev.ate.rot.rmse * deg,
        rpe=rpe,
        warnings=tuple(ev.warnings),
    )
