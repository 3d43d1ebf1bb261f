"""``hvio demo``: the main job end to end on a built-in example: ``hvio survey`` on a short
simulated tank survey, ending with the report's tables in the terminal and where it is.

Stages run in order and each writes into the demo folder: the simulated recording
(sequence/), the survey (survey/: run, evaluation, detector, report.html) and the runtime
checks. The later stages of the toolkit (census, loop closure, reconstruction) appear in the
report when the survey runs them.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from hybrid_vio.cli.args import path_arg
from hybrid_vio.progress import Reporter, add_progress_args

ORDER = 10
DEMO_MARKER = "demo.json"  # an earlier demo's folder: replaced without --overwrite
DEMO_DURATION_S = 30.0  # one lane, the turn and most of the way back
DEMO_RENDER_SCALE = 0.5  # 320 x 240 px


def register(sub) -> None:
    p = sub.add_parser("demo", help="hvio survey on a built-in short simulated survey; prints where the report is")
    p.add_argument(
        "--out",
        default="runs/demo",
        type=path_arg,
        help="run folder (default: runs/demo); an earlier demo there is replaced, any other non-empty "
        "folder is refused without --overwrite",
    )
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out that is not a demo folder")
    add_progress_args(p)
    p.set_defaults(handler=run)


def demo_scene():
    """The paper's tank scene cut to an 8 x 4.6 m corner with two lanes (the same water, floor,
    rig and animal mix), so that 30 s cover a lane, the turn and most of the way back."""
    from hybrid_vio.sim.config import load_scene

    s = load_scene("tank_survey")
    return dataclasses.replace(
        s,
        name="demo_tank",
        seabed=dataclasses.replace(s.seabed, size_m=(8.0, 4.6)),
        animals=dataclasses.replace(s.animals, counts={"sea_cucumber": 10, "sea_urchin": 10, "scallop": 8}),
        trajectory=dataclasses.replace(s.trajectory, lanes=2, margin_m=1.5, revisit=False),
    )


def _stage_simulate(out: Path, reporter: Reporter) -> dict:
    """The short simulated survey (stereo + IMU + pressure + animals, with ground truth)."""
    from hybrid_vio.sim.simulate import simulate

    with reporter.bar("simulate", None, "frame") as bar:

        def progress(i: int, n: int) -> None:
            bar.total = n
            bar.set(i)

        return simulate(
            demo_scene(),
            seed=0,
            out_dir=out / "sequence",
            duration_s=DEMO_DURATION_S,
            overwrite=True,
            render_scale=DEMO_RENDER_SCALE,
            write_depth=False,
            progress=progress,
        )


def _survey(out: Path, reporter: Reporter):
    """``hvio survey`` on it: the command a user runs on a dive, parsed from its own flags."""
    from hybrid_vio.cli.main import build_parser
    from hybrid_vio.cli.survey_cmd import command_line, survey

    config = Path(__file__).resolve().parents[2] / "configs" / "runtime" / "tank_survey.yaml"
    args = build_parser().parse_args(["survey", "--seq", str(out / "sequence"), "--config", str(config), "--out", str(out / "survey")])
    return survey(args, reporter, command_line(args))


def _stage_runtime_versions(out: Path, reporter: Reporter) -> dict:
    from hybrid_vio.runtime import native

    return native.versions()


def _stage_reliability_model(out: Path, reporter: Reporter) -> dict:
    """Exports the reliability net and runs it through the C++ runtime (ONNX Runtime)."""
    import numpy as np
    import torch

    from export.reliability import export_reliability_net
    from hybrid_vio.runtime import native
    from reliability_net.model import EVIDENCE_FEATURES, ReliabilityNet

    torch.manual_seed(0)
    path = out / "models" / "reliability_net.onnx"
    export_reliability_net(ReliabilityNet(), path, model_version="untrained-seed-0")
    model = native.OnnxModel(str(path), "reliability_net")
    evidence = np.random.default_rng(0).normal(size=(256, len(EVIDENCE_FEATURES))).astype(np.float32)
    t0 = time.perf_counter()
    (weights,) = model.run([evidence])
    dt_ms = (time.perf_counter() - t0) * 1e3
    return {
        "model": str(path),
        "n_features": int(weights.shape[0]),
        "weight_range": [float(weights.min()), float(weights.max())],
        "cpp_inference_ms": round(dt_ms, 3),
    }


def _survey_summary(report, out: Path) -> dict:
    """demo.json's survey entry: where the report is and its headline numbers."""
    from hybrid_vio.report.results import AccuracyResult, DetectionResult

    entry = {
        "report": str(out / "survey" / "report.html"),
        "numbers": str(out / "survey" / "survey.json"),
        "status": report.health.status,
        "frames": report.health.frames,
        "realtime_factor": round(report.health.realtime_factor, 2),
    }
    if isinstance(report.accuracy, AccuracyResult):
        entry.update(
            ate_rmse_m=round(report.accuracy.ate_rmse_m, 4),
            ate_percent_of_path=round(report.accuracy.ate_percent_of_path, 3),
            path_m=round(report.accuracy.path_length_m, 3),
        )
    if isinstance(report.detections, DetectionResult):
        entry["detections_per_species"] = dict(zip(report.detections.species, report.detections.detections_per_species))
    return entry


def run(args) -> int:
    from hybrid_vio.cli.survey_cmd import print_summary
    from hybrid_vio.io.atomic import replaced_in_place, write_text_atomic

    out = Path(args.out)
    reporter = Reporter.from_args(args)
    summary = {}
    # built at its final path (run.json and demo.json record it); the old folder comes back on failure
    with replaced_in_place(out, overwrite=args.overwrite, owned_marker=DEMO_MARKER):
        t0 = time.perf_counter()
        summary["simulate"] = _stage_simulate(out, reporter)
        reporter.write(f"[demo] simulate: done in {time.perf_counter() - t0:.1f} s")
        t0 = time.perf_counter()
        report = _survey(out, reporter)
        summary["survey"] = _survey_summary(report, out)
        reporter.write(f"[demo] survey: done in {time.perf_counter() - t0:.1f} s")
        for name, stage in (("runtime", _stage_runtime_versions), ("reliability_model", _stage_reliability_model)):
            t0 = time.perf_counter()
            summary[name] = stage(out, reporter)
            reporter.write(f"[demo] {name}: done in {time.perf_counter() - t0:.2f} s")
        write_text_atomic(out / DEMO_MARKER, json.dumps(summary, indent=2))
    print()
    print_summary(report, out / "survey")
    print(f"        every stage's summary: {out / DEMO_MARKER}")
    return 5 if report.health.status == "failed" else 0  # as hvio survey
