"""Evaluation of a detector ONNX through the C++ runtime (the code the vehicle runs) on a COCO set."""

from __future__ import annotations

import time
from pathlib import Path

from hybrid_vio.errors import InputError
from hybrid_vio.eval.detection_metrics import DetectionRecord, coco_map, load_coco_ground_truth

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MODEL = REPO_ROOT / "models" / "detector" / "uodd_detector.onnx"
EVAL_SCORE_THRESHOLD = 0.05  # COCO practice: keep low-score detections, the metric ranks them
EVAL_MAX_DETECTIONS = 100


def evaluate_detector(model: str | Path, images: str | Path, annotations: str | Path, max_images: int = 0, progress=None) -> dict:
    """mAP@0.5 and mAP@0.5:0.95 (overall, per class) of ``model`` run by hvio::perception::Detector."""
    from hybrid_vio.runtime import native

    images = Path(images)
    if not images.is_dir():
        raise InputError(f"--images: folder {images} not found")
    gt = load_coco_ground_truth(annotations)
    detector = native.Detector(str(model), score_threshold=EVAL_SCORE_THRESHOLD, max_detections=EVAL_MAX_DETECTIONS)
    names = detector.class_names
    by_name = {c["name"]: c["id"] for c in gt.loadCats(gt.getCatIds())}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise InputError(f"{annotations}: the model's classes {missing} are not categories of this file ({sorted(by_name)})")
    entries = sorted(gt.loadImgs(gt.getImgIds()), key=lambda im: im["file_name"])
    if max_images:
        entries = entries[:max_images]
    records: list[DetectionRecord] = []
    t_infer = 0.0
    it = progress(entries, desc="detecting") if progress else entries
    for im in it:
        path = images / im["file_name"]
        if not path.is_file():
            raise InputError(f"{annotations}: image '{im['file_name']}' not found in {images}")
        t0 = time.perf_counter()
        dets = detector.detect_file(str(path))
        t_infer += time.perf_counter() - t0
        records += [DetectionRecord(im["id"], by_name[d.class_name], d.score, d.box_px) for d in dets]
    result = coco_map(gt, records, [im["id"] for im in entries])
    result.update(
        model=str(model),
        contract_model_version=_model_version(detector),
        runtime="C++ hvio::perception::Detector (ONNX Runtime, 1 thread)",
        score_threshold=EVAL_SCORE_THRESHOLD,
        mean_ms_per_image_incl_jpeg_decode=round(1e3 * t_infer / max(1, len(entries)), 2),
    )
    return result


def _model_version(detector) -> str:
    import json

    return json.loads(detector.contract_json).get("model_version", "")
