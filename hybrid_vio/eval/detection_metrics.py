"""COCO detection metrics (pycocotools): mAP@0.5 and mAP@0.5:0.95, overall and per class."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError


@dataclass(frozen=True)
class DetectionRecord:
    """One detection in COCO terms: image id, COCO category id, xyxy box in image pixels."""

    image_id: int
    category_id: int
    score: float
    box_xyxy: tuple[float, float, float, float]


def load_coco_ground_truth(annotations: str | Path):
    from pycocotools.coco import COCO

    path = Path(annotations)
    if not path.is_file():
        raise InputError(f"{path}: COCO annotation file not found")
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            gt = COCO(str(path))
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a COCO annotation file ({exc})") from None
    return gt


def coco_map(gt, detections: list[DetectionRecord], image_ids: list[int] | None = None) -> dict:
    """COCO bbox evaluation. Returns {"map50", "map50_95", "per_class": {name: {...}}, "n_images",
    "n_detections"}; a class without ground truth in the evaluated images reports None."""
    from pycocotools.cocoeval import COCOeval

    ids = sorted(gt.getImgIds()) if image_ids is None else sorted(image_ids)
    cats = sorted(gt.getCatIds())
    names = {c["id"]: c["name"] for c in gt.loadCats(cats)}
    result = {"n_images": len(ids), "n_detections": len(detections)}
    if not detections:
        result.update(map50=0.0, map50_95=0.0, per_class={names[c]: {"map50": 0.0, "map50_95": 0.0} for c in cats})
        return result
    dets = [
        {
            "image_id": int(d.image_id),
            "category_id": int(d.category_id),
            "score": float(d.score),
            "bbox": [
                float(d.box_xyxy[0]),
                float(d.box_xyxy[1]),
                float(d.box_xyxy[2] - d.box_xyxy[0]),
                float(d.box_xyxy[3] - d.box_xyxy[1]),
            ],
        }
        for d in detections
    ]
    with contextlib.redirect_stdout(io.StringIO()):
        dt = gt.loadRes(dets)
        ev = COCOeval(gt, dt, "bbox")
        ev.params.imgIds = ids
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    precision = ev.eval["precision"]  # [T iou, R recall, K cat, A area, M maxdets]
    iou50 = int(np.argmin(np.abs(ev.params.iouThrs - 0.5)))

    def ap(p: np.ndarray) -> float | None:
        p = p[p > -1]
        return float(p.mean()) if p.size else None

    per_class = {}
    for k, c in enumerate(ev.params.catIds):
        per_class[names[c]] = {
            "map50": ap(precision[iou50, :, k, 0, -1]),
            "map50_95": ap(precision[:, :, k, 0, -1]),
            "n_gt": len(gt.getAnnIds(imgIds=ids, catIds=[c])),
        }
    result.update(map50=float(ev.stats[1]), map50_95=float(ev.stats[0]), per_class=per_class)
    return result
