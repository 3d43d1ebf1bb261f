"""``hvio demo``: the main job end to end on a built-in default, as far as the pipeline exists.

Stages run in order and each writes into the run folder; every later stage of the toolkit
(simulation, estimation, census, reconstruction) joins this list when it lands.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from hybrid_vio.cli.args import path_arg

ORDER = 10
DEMO_MARKER = "demo.json"  # an earlier demo's folder: replaced without --overwrite


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the whole pipeline on a built-in short example")
    p.add_argument("--out", default="runs/demo", type=path_arg,
                   help="run folder (default: runs/demo); an earlier demo there is replaced, any other non-empty "
                        "folder is refused without --overwrite")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out that is not a demo folder")
    p.set_defaults(handler=run)


def _stage_runtime_versions(out: Path) -> dict:
    from hybrid_vio.runtime import native

    return native.versions()


def _stage_reliability_model(out: Path) -> dict:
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
    return {"model": str(path), "n_features": int(weights.shape[0]),
            "weight_range": [float(weights.min()), float(weights.max())], "cpp_inference_ms": round(dt_ms, 3)}


def _stage_simulate(out: Path) -> dict:
    """A short simulated tank survey (stereo + IMU + pressure + animals, half resolution)."""
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    return simulate(load_scene("tank_survey"), seed=0, out_dir=out / "sequence", short=True, overwrite=True,
                    render_scale=0.5)


def _stage_estimate(out: Path) -> dict:
    """The onboard pipeline (C++ front-end + GTSAM estimator) on the simulated survey, scored
    against the simulator's ground truth with the evaluation suite (SE3 alignment)."""
    from hybrid_vio.eval.evaluate import EvalOptions, evaluate_trajectory
    from hybrid_vio.eval.plots import plot_traj_evaluation
    from hybrid_vio.io.asl import AslSequence
    from hybrid_vio.io.trajectory_formats import read_tum
    from hybrid_vio.runtime import native

    config = Path(__file__).resolve().parents[2] / "configs" / "runtime" / "tank_survey.yaml"
    run_dir = out / "run"
    summary = native.run_sequence(str(out / "sequence"), str(config), str(run_dir))
    ev = evaluate_trajectory(AslSequence(out / "sequence").groundtruth, read_tum(run_dir / "trajectory.tum"),
                             EvalOptions(align="se3"), skip_empty_rpe=True)
    plot_traj_evaluation(ev, run_dir / "trajectory.png", title="hvio demo: tank survey (simulated)")
    from hybrid_vio.io.run_mcap import write_run_mcap

    write_run_mcap(run_dir, out / "sequence")
    return {"run": str(run_dir), "frames": summary["counts"]["frames"], "keyframes": summary["counts"]["keyframes"],
            "divergences": summary["failures"]["divergences"], "ate_rmse_m": round(ev.ate.trans.rmse, 4),
            "ate_percent_of_path": round(ev.ate_percent_of_path, 3), "path_m": round(ev.gt_path_length_m, 3),
            "realtime_factor": round(summary["timing"]["realtime_factor"], 2),
            "plot": str(run_dir / "trajectory.png"), "foxglove": str(run_dir / "run.mcap")}


def _stage_detector(out: Path) -> dict:
    """The shipped species detector through the C++ runtime on the simulated survey's left
    frames: detections per species against the animals the simulator says are in view, COCO
    mAP against its boxes (a real-to-sim transfer figure: the model never saw a render), and
    a few frames drawn with both (green: truth, red: detections). One detection pass serves
    all three: the metric keeps low scores (COCO practice), counts and drawings use 0.3."""
    import cv2

    from hybrid_vio.eval.detection_metrics import DetectionRecord, coco_map, load_coco_ground_truth
    from hybrid_vio.eval.detector_eval import DEFAULT_MODEL, EVAL_MAX_DETECTIONS, EVAL_SCORE_THRESHOLD
    from hybrid_vio.runtime import native

    shown_score = 0.3
    cam_dir = out / "sequence" / "mav0" / "cam0"
    annotations = cam_dir / "annotations.json"
    gt = load_coco_ground_truth(annotations)
    names = {c["id"]: c["name"] for c in gt.loadCats(gt.getCatIds())}
    cat_of = {n: c for c, n in names.items()}
    detector = native.Detector(str(DEFAULT_MODEL), score_threshold=EVAL_SCORE_THRESHOLD,
                               max_detections=EVAL_MAX_DETECTIONS)
    counts = {name: 0 for name in detector.class_names}
    truth = {name: 0 for name in names.values()}
    records: list[DetectionRecord] = []
    frames = out / "detector"
    frames.mkdir(parents=True, exist_ok=True)  # cv2.imwrite below reports no reason: check each write
    images = sorted(gt.loadImgs(gt.getImgIds()), key=lambda im: im["file_name"])
    drawn = {images[k]["id"] for k in range(0, len(images), max(1, len(images) // 4))}
    for im in images:
        image = cv2.imread(str(cam_dir / "data" / im["file_name"]), cv2.IMREAD_COLOR)
        dets = detector.detect(image, t_ns=int(im["timestamp_ns"]))  # before anything is drawn on it
        for a in gt.loadAnns(gt.getAnnIds(imgIds=[im["id"]])):
            truth[names[a["category_id"]]] += 1
            if im["id"] in drawn:
                x, y, w, h = (int(round(v)) for v in a["bbox"])
                cv2.rectangle(image, (x, y), (x + w, y + h), (0, 200, 0), 1)
        for d in dets:
            records.append(DetectionRecord(im["id"], cat_of[d.class_name], d.score, d.box_px))
            if d.score < shown_score:
                continue
            counts[d.class_name] += 1
            if im["id"] in drawn:
                x0, y0, x1, y1 = (int(round(v)) for v in d.box_px)
                cv2.rectangle(image, (x0, y0), (x1, y1), (0, 0, 255), 1)
                cv2.putText(image, f"{d.class_name} {d.score:.2f}", (x0, max(8, y0 - 2)), cv2.FONT_HERSHEY_SIMPLEX,
                            0.3, (0, 0, 255), 1)
        if im["id"] in drawn and not cv2.imwrite(str(frames / im["file_name"]), image):
            from hybrid_vio.errors import OutputError

            raise OutputError(f"{frames / im['file_name']}: cannot write (OpenCV could not encode or save it)")
    report = coco_map(gt, records, [im["id"] for im in images])
    return {"model": str(DEFAULT_MODEL), "frames": len(images), "source": str(cam_dir),
            "detections_per_species": counts, "score_threshold": shown_score, "visible_animals_per_species": truth,
            "sim_map50": round(report["map50"], 3),
            "sim_map50_per_class": {k: (None if v["map50"] is None else round(v["map50"], 3))
                                    for k, v in report["per_class"].items()},
            "annotated": str(frames)}


STAGES = (
    ("simulate", _stage_simulate),
    ("estimate", _stage_estimate),
    ("runtime", _stage_runtime_versions),
    ("reliability_model", _stage_reliability_model),
    ("detector", _stage_detector),
)


def run(args) -> int:
    from hybrid_vio.io.atomic import replaced_in_place, write_text_atomic

    out = Path(args.out)
    summary = {}
    # built at its final path (run.json and demo.json record it); the old folder comes back on failure
    with replaced_in_place(out, overwrite=args.overwrite, owned_marker=DEMO_MARKER):
        for name, stage in STAGES:
            t0 = time.perf_counter()
            summary[name] = stage(out)
            print(f"[demo] {name}: done in {time.perf_counter() - t0:.2f} s")
        write_text_atomic(out / DEMO_MARKER, json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    print(f"[demo] summary written to {out / 'demo.json'}")
    return 0
