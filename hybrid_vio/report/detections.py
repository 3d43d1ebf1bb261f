"""The shipped species detector (C++ runtime, hvio::perception::Detector) on a run's keyframes.

One detection pass at the COCO evaluation threshold serves both the metric (where the
recording carries boxes of the animals in view) and, filtered at ``SHOWN_SCORE``, the counts,
the per-keyframe CSV and the drawn examples. These are detections per keyframe, not animals.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import OutputError
from hybrid_vio.report.results import DetectionExample, DetectionResult, DetectionTruth, Figure

SHOWN_SCORE = 0.3  # the runtime's default threshold: what the counts and drawings use
MAX_EXAMPLES = 6
EXAMPLE_MIN_WIDTH_PX = 480  # smaller frames are enlarged before drawing, so labels stay legible


@dataclass
class _Frame:
    t_ns: int
    image_bgr: np.ndarray
    dets: list  # native.Detection, score >= the evaluation threshold


def _bgr8(img: np.ndarray) -> np.ndarray:
    """An 8-bit BGR image for the detector from whatever the reader decoded (mono, 16-bit)."""
    import cv2

    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    return img[:, :, :3] if img.shape[2] == 4 else img


def _keyframe_images(seq, keyframes_t_ns: set[int]):
    """(t_ns, BGR image) of cam0 at each keyframe stamp, in time order."""
    for f in seq.iter_images(0):
        if f.t_ns in keyframes_t_ns:
            yield f.t_ns, _bgr8(f.image.decode())


def _truth(cam_dir: Path | None):
    """COCO ground truth of the recording's cam0 (annotations.json) and image id by stamp, or None."""
    if cam_dir is None or not (cam_dir / "annotations.json").is_file():
        return None
    from hybrid_vio.eval.detection_metrics import load_coco_ground_truth

    gt = load_coco_ground_truth(cam_dir / "annotations.json")
    return gt, {int(im["timestamp_ns"]): im["id"] for im in gt.loadImgs(gt.getImgIds()) if "timestamp_ns" in im}


def detect_keyframes(
    seq, keyframes_t_ns: list[int], model: Path, out_dir: Path, rel_dir: str, reporter, cam_dir: Path | None = None
) -> DetectionResult:
    """Runs the detector on cam0's keyframes; writes the example PNGs and detections.csv into
    ``out_dir`` (= the report folder / ``rel_dir``)."""
    from hybrid_vio.eval.detector_eval import EVAL_MAX_DETECTIONS, EVAL_SCORE_THRESHOLD
    from hybrid_vio.runtime import native

    detector = native.Detector(str(model), score_threshold=EVAL_SCORE_THRESHOLD, max_detections=EVAL_MAX_DETECTIONS)
    species = tuple(detector.class_names)
    frames: list[_Frame] = []
    t_detect = 0.0
    with reporter.bar("detect", len(set(keyframes_t_ns)), "keyframe") as bar:
        for t_ns, image in _keyframe_images(seq, set(keyframes_t_ns)):
            t0 = time.perf_counter()
            frames.append(_Frame(t_ns, image, list(detector.detect(image, t_ns=t_ns))))
            t_detect += time.perf_counter() - t0
            bar.update(1)
    shown = [[d for d in f.dets if d.score >= SHOWN_SCORE] for f in frames]
    per_species = [sum(1 for ds in shown for d in ds if d.class_name == s) for s in species]
    frames_per_species = [sum(1 for ds in shown if any(d.class_name == s for d in ds)) for s in species]
    truth = _truth(cam_dir)
    scored = _score(truth, frames, species, str(cam_dir / "annotations.json")) if truth else None
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_name = "detections.csv"
    counts = tuple((f.t_ns, tuple(sum(1 for d in ds if d.class_name == s) for s in species)) for f, ds in zip(frames, shown))
    _write_csv(out_dir / csv_name, counts, shown, species)
    examples = _examples(frames, shown, truth, out_dir, rel_dir)
    version = json.loads(detector.contract_json).get("model_version", "")
    return DetectionResult(
        model=model.name,
        model_version=version,
        score_threshold=SHOWN_SCORE,
        frames_examined=len(frames),
        frames_with_detections=sum(1 for ds in shown if ds),
        species=species,
        detections_per_species=tuple(per_species),
        frames_per_species=tuple(frames_per_species),
        mean_ms_per_frame=1e3 * t_detect / max(1, len(frames)),
        examples=examples,
        csv_file=f"{rel_dir}/{csv_name}",
        truth=scored,
        keyframe_counts=counts,
    )


def _score(truth, frames: list[_Frame], species: tuple[str, ...], source: str) -> DetectionTruth:
    """Visible animals per species on the examined keyframes and COCO mAP@0.5 of all detections."""
    from hybrid_vio.eval.detection_metrics import DetectionRecord, coco_map

    gt, id_of = truth
    cat_of = {c["name"]: c["id"] for c in gt.loadCats(gt.getCatIds())}
    ids = [id_of[f.t_ns] for f in frames if f.t_ns in id_of]
    anns = gt.loadAnns(gt.getAnnIds(imgIds=ids)) if ids else []
    name_of = {v: k for k, v in cat_of.items()}
    visible = tuple(sum(1 for a in anns if name_of[a["category_id"]] == s) for s in species)
    if not anns:
        return DetectionTruth(source, visible, None, tuple(None for _ in species))
    records = [
        DetectionRecord(id_of[f.t_ns], cat_of[d.class_name], d.score, d.box_px)
        for f in frames
        if f.t_ns in id_of
        for d in f.dets
        if d.class_name in cat_of
    ]
    rep = coco_map(gt, records, ids)
    per = tuple(rep["per_class"].get(s, {}).get("map50") for s in species)
    return DetectionTruth(source, visible, rep["map50"], per)


def _write_csv(path: Path, counts: tuple, shown: list[list], species: tuple[str, ...]) -> None:
    from hybrid_vio.io.atomic import write_text_atomic

    lines = ["t_ns," + ",".join(f"{s}_detections" for s in species) + ",best_score"]
    for (t_ns, n), ds in zip(counts, shown):
        best = max((d.score for d in ds), default=0.0)
        lines.append(f"{t_ns}," + ",".join(map(str, n)) + f",{best:.3f}")
    write_text_atomic(path, "\n".join(lines) + "\n")


def _pick(shown: list[list], k: int) -> list[int]:
    """Up to ``k`` keyframes with detections spread over the survey: the keyframes with one are
    cut into ``k`` runs in time order and the richest of each run is shown."""
    with_dets = [i for i, ds in enumerate(shown) if ds]
    runs = np.array_split(np.array(with_dets, dtype=np.int64), min(k, len(with_dets))) if with_dets else []
    return [int(max(r, key=lambda i: (len(shown[i]), max(d.score for d in shown[i])))) for r in runs]


def _examples(frames: list[_Frame], shown: list[list], truth, out_dir: Path, rel_dir: str) -> tuple:
    import cv2

    from hybrid_vio.io.atomic import write_bytes_atomic

    examples = []
    for i in _pick(shown, MAX_EXAMPLES):
        f = frames[i]
        scale = max(1.0, EXAMPLE_MIN_WIDTH_PX / f.image_bgr.shape[1])
        img = cv2.resize(f.image_bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        if truth is not None and f.t_ns in truth[1]:  # green: the boxes the simulator says are in view
            for a in truth[0].loadAnns(truth[0].getAnnIds(imgIds=[truth[1][f.t_ns]])):
                x, y, w, h = (v * scale for v in a["bbox"])
                cv2.rectangle(img, (int(x), int(y)), (int(x + w), int(y + h)), (0, 200, 0), 1)
        for d in shown[i]:  # red: detections, with species and score
            x0, y0, x1, y1 = (int(round(v * scale)) for v in d.box_px)
            cv2.rectangle(img, (x0, y0), (x1, y1), (0, 0, 255), 2)
            cv2.putText(
                img, f"{d.class_name} {d.score:.2f}", (x0, max(12, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 255), 1, cv2.LINE_AA
            )
        name = f"keyframe_{f.t_ns}.png"
        ok, png = cv2.imencode(".png", img)
        if not ok:
            raise OutputError(f"{out_dir / name}: OpenCV could not encode the image")
        write_bytes_atomic(out_dir / name, png.tobytes())
        names = [d.class_name for d in shown[i]]
        what = ", ".join(f"{names.count(n)} {n}" for n in dict.fromkeys(names))
        when = f"{(f.t_ns - frames[0].t_ns) * 1e-9:.2f} s after the first keyframe"
        examples.append(
            DetectionExample(f.t_ns, Figure(f"{rel_dir}/{name}", f"{when}: {what}"), tuple((d.class_name, d.score) for d in shown[i]))
        )
    return tuple(examples)
