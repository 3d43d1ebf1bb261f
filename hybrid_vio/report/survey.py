"""``hvio survey``'s stages: run the pipeline, evaluate, detect, draw, and write the report.

Each stage returns the typed result of its section (results.py) or a :class:`NotRun` saying
why it did not run; :func:`write_report` turns a :class:`SurveyReport` into report.html,
report.md and survey.json. The census (#21), loop closure (#19) and reconstruction (#22) join
as stages of their own here and replace their ``NotRun``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.report.results import DetectionResult, Figure, NotRun, SurveyMeta, SurveyReport

SURVEY_MARKER = "survey.json"  # marks a folder as an earlier survey output (replaced without --overwrite)
RUN_DIR = "run"
FIG_DIR = "figures"


@dataclass(frozen=True)
class SurveyOptions:
    reconstruct: int = 0  # the N best-seen specimens to rebuild (#22)
    reconstruct_budget_s: float = 110.0  # training time per specimen
    detect: bool = True
    mcap: bool = True
    detector_model: Path | None = None  # None: the shipped models/detector/uodd_detector.onnx


def _evaluate(seq, est, reporter):
    """(AccuracyResult | NotRun, evaluation or None), with `hvio eval traj`'s default options."""
    from hybrid_vio.eval.evaluate import EvalOptions, RpeDelta, evaluate_trajectory

    gt = seq.groundtruth
    if gt is None or len(gt) == 0:
        return NotRun("the recording carries no ground-truth trajectory."), None
    if est is None:
        return NotRun("the run wrote no trajectory to score (see Run health)."), None
    options = EvalOptions(rpe_deltas=(RpeDelta.parse("1f"), RpeDelta.parse("1m")))  # eval traj's defaults
    try:
        ev = evaluate_trajectory(gt, est, options, skip_empty_rpe=True)
    except InputError as exc:  # no matching stamps, too few poses: the report says why
        return NotRun(f"the trajectory could not be scored against the ground truth: {exc}"), None
    from hybrid_vio.report.collect import accuracy_from_evaluation

    reporter.detail(f"[survey] ATE RMSE {ev.ate.trans.rmse:.4f} m over {len(ev.pair)} matched poses")
    return accuracy_from_evaluation(ev), ev


def _read_trajectory(path: Path):
    from hybrid_vio.io.trajectory_formats import read_tum

    if not path.is_file():
        return None
    with open(path) as f:
        if not any(line.strip() and not line.startswith("#") for line in f):
            return None  # a run that never initialised writes the header only
    return read_tum(path)


def _positions_at(t_ns: np.ndarray, traj_t_ns: np.ndarray, p_w: np.ndarray) -> np.ndarray:
    """Positions of a trajectory at exact stamps (keyframes are frames of the trajectory)."""
    idx = np.searchsorted(traj_t_ns, t_ns)
    ok = (idx < len(traj_t_ns)) & (traj_t_ns[np.minimum(idx, len(traj_t_ns) - 1)] == t_ns)
    return p_w[idx[ok]]


def _trajectory_figure(est, ev, detections, out: Path) -> Figure | NotRun:
    from hybrid_vio.report.plots import plot_survey_top_view

    if est is None:
        return NotRun("the run wrote no trajectory (see Run health).")
    if ev is not None:  # the estimate in the truth's frame, as the evaluation aligned it
        p_est, _ = ev.alignment.apply(est.p_w, np.repeat(np.eye(3)[None], len(est.p_w), axis=0))
    else:
        p_est = est.p_w
    marks = {}
    if isinstance(detections, DetectionResult):
        for k, s in enumerate(detections.species):
            t = np.array([t for t, n in detections.keyframe_counts if n[k] > 0], dtype=np.int64)
            marks[s] = _positions_at(t, est.t_ns, p_est)
    name = f"{FIG_DIR}/trajectory.png"
    title = "top view: estimate" + (" and ground truth" if ev is not None else "") + ", keyframes with detections"
    plot_survey_top_view(p_est, out / name, title, ev.pair.p_gt if ev is not None else None, marks)
    caption = (
        "Top view of the estimated path"
        + (" (aligned to the ground truth, black)" if ev is not None else "")
        + "; markers: the keyframes where the detector saw each species."
    )
    return Figure(name, caption)


def _detections(args, kind, seq, out: Path, options: SurveyOptions, reporter) -> DetectionResult | NotRun:
    from hybrid_vio.eval.detector_eval import DEFAULT_MODEL
    from hybrid_vio.report.detections import detect_keyframes

    if not options.detect:
        return NotRun("skipped (--no-detect).")
    kf = _read_trajectory(out / RUN_DIR / "keyframes.tum")
    if kf is None:
        return NotRun("the run selected no keyframes (see Run health).")
    cam_dir = Path(args.seq) / "mav0" / "cam0" if kind == "asl" else None
    return detect_keyframes(
        seq,
        [int(t) for t in kf.t_ns],
        Path(options.detector_model or DEFAULT_MODEL),
        out / FIG_DIR / "detections",
        f"{FIG_DIR}/detections",
        reporter,
        cam_dir,
    )


def _open(args, kind):
    from hybrid_vio.io import open_sequence

    return open_sequence(
        args.seq, kind=kind, topic_map=args.topic_map, calib=tuple(args.calib) if args.calib else None, rig=args.rig, max_imu_gap_ns=None
    )


def run_survey(args, kind: str, out: Path, options: SurveyOptions, reporter, command: str) -> SurveyReport:
    """Every stage into the (staged) folder ``out``; returns the report's content."""
    from hybrid_vio.cli.run_cmd import run_pipeline
    from hybrid_vio.report.collect import health_from_run_json

    t0 = time.perf_counter()
    reporter.write(f"[survey] 1/4 pipeline on {args.seq}")
    info = run_pipeline(args, kind, str(out / RUN_DIR), False, options.mcap, reporter)
    health = health_from_run_json(info, str(out / RUN_DIR / "run.json"))
    reporter.write(
        f"[survey] run: {health.status}, {health.frames} frames, {health.keyframes} keyframes, "
        f"real-time factor {health.realtime_factor:.2f}"
    )
    seq = _open(args, kind)
    est = _read_trajectory(out / RUN_DIR / "trajectory.tum")
    reporter.write("[survey] 2/4 evaluation against ground truth")
    accuracy, ev = _evaluate(seq, est, reporter)
    if ev is not None:
        from hybrid_vio.eval.plots import plot_traj_evaluation

        name = f"{FIG_DIR}/accuracy.png"
        plot_traj_evaluation(ev, out / name, title=f"{Path(args.seq).name}: estimate vs ground truth")
        accuracy = dataclasses.replace(
            accuracy, figure=Figure(name, "Matched poses (left) and the absolute translation error over time (right).")
        )
    reporter.write("[survey] 3/4 species detector on the keyframes")
    detections = _detections(args, kind, seq, out, options, reporter)
    from hybrid_vio.report.census import census_stage  # issue 21 (docs/census.md)

    census = census_stage(out / RUN_DIR, out, Path(args.seq) if kind == "asl" else None)
    from hybrid_vio.report.loops import loops_stage
    from hybrid_vio.report.specimens import specimens_stage

    loops = loops_stage(info, out / RUN_DIR)
    specimens = specimens_stage(Path(args.seq), out / RUN_DIR, out, options.reconstruct, options.reconstruct_budget_s, reporter)
    reporter.write("[survey] 4/4 figures and report")
    trajectory = _trajectory_figure(est, ev, detections, out)
    meta = SurveyMeta(
        sequence=str(args.seq),
        source_format=kind,
        config=str(args.config),
        run_folder=RUN_DIR,
        mode=str(info.get("mode", "")),
        versions=dict(info.get("versions", {})),
        command=command,
        created_utc=time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
    )
    reporter.detail(f"[survey] stages took {time.perf_counter() - t0:.1f} s")
    return SurveyReport(
        meta=meta,
        health=health,
        trajectory=trajectory,
        accuracy=accuracy,
        detections=detections,
        census=census,
        loops=loops,
        specimens=specimens,
        files=_files(out, detections, census),
    )


def _files(out: Path, detections, census=None) -> tuple[tuple[str, str], ...]:
    rows = [
        ("report.html", "this report, one self-contained file"),
        ("report.md", "the same report as Markdown (figures beside it)"),
        (SURVEY_MARKER, "every number of the report, for scripts"),
        (
            f"{RUN_DIR}/",
            "the run folder of `hvio run`: trajectory.tum, keyframes.tum, run.json, timing.csv, "
            "landmarks.ply" + (", run.mcap" if (out / RUN_DIR / "run.mcap").exists() else ""),
        ),
        (f"{FIG_DIR}/", "the figures of the report as PNG"),
    ]
    if isinstance(detections, DetectionResult):
        rows.append((detections.csv_file, "detections per keyframe and species (not a census)"))
    if census is not None and not isinstance(census, NotRun):
        rows.append(("census.csv", "the census per species: count, coverage area, density, density centre"))
    else:
        rows.append(("census.csv", "not written: the run made no census (census.enabled)"))
    if (out / "specimens").is_dir():
        rows.append(
            (
                "specimens/",
                "per rebuilt animal: specimen.ply (3DGS layout), points.ply, morphometrics.json, "
                "metrics.json, held-out renders beside their targets",
            )
        )
    return tuple(rows)


def write_report(report: SurveyReport, out: Path) -> None:
    """report.html, report.md and survey.json into ``out`` (figures are already there)."""
    from hybrid_vio.io.atomic import write_text_atomic
    from hybrid_vio.report.render import page_html, page_md
    from hybrid_vio.report.sections import all_sections

    sections = all_sections(report)
    title = f"Survey report: {'/'.join(Path(report.meta.sequence).parts[-3:])}"
    subtitle = (
        f"hvio survey, {report.meta.created_utc} UTC; run status {report.health.status}; "
        "a stage that did not run is marked 'not run', with why"
    )
    write_text_atomic(out / "report.html", page_html(title, subtitle, sections, out))
    write_text_atomic(out / "report.md", page_md(title, subtitle, sections))
    write_text_atomic(out / SURVEY_MARKER, json.dumps(dataclasses.asdict(report), indent=1, default=str) + "\n")
