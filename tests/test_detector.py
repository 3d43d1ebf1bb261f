"""Species detector (issue 8): training smoke/resume/determinism, assignment, metrics, export
contract, refusal of broken models, and parity torch vs onnxruntime-Python vs the C++ runtime."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch

from detection_training.config import DataConfig, DetectorTrainConfig, ModelConfig, OptimConfig
from detection_training.decode import DecodeParams, decode, grid_points
from detection_training.loss import assign
from detection_training.model import Detector, points
from detection_training.procedural import render_seafloor
from export.contract import CONTRACT_KEY
from export.detector import export_detector, load_checkpoint
from hybrid_vio.errors import ConfigError, ModelError

CLASSES = ["sea_cucumber", "sea_urchin", "scallop"]
REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "models" / "detector" / "uodd_detector.onnx"
# C++ vs onnxruntime-Python + numpy decoding on the same input tensor: both run the same graph
# with the same ORT library, so outputs agree to float32 rounding; boxes to 1e-3 px, scores 1e-5.
BOX_TOL_PX = 1e-3
SCORE_TOL = 1e-5


@pytest.fixture(scope="module")
def native():
    from hybrid_vio.runtime import native as n

    return n


@pytest.fixture(scope="module")
def seeded_onnx(tmp_path_factory) -> tuple[Path, Detector]:
    torch.manual_seed(3)
    model = Detector(3, widths=(8, 16, 16, 32, 32), depths=(1, 1, 1, 1), fpn_channels=16).eval()
    path = tmp_path_factory.mktemp("det") / "seeded.onnx"
    export_detector(model, path, CLASSES, 128, 96, "test-seed-3")
    return path, model


def tiny_config(root: Path, tmp: Path, epochs: int) -> DetectorTrainConfig:
    return DetectorTrainConfig(
        data=DataConfig(root=str(root), max_train_images=8, max_val_images=4, cache_dir=str(tmp / "cache")),
        out_dir=str(tmp / "out"),
        model=ModelConfig(input_width=128, input_height=96, widths=[8, 16, 16, 32, 32], depths=[1, 1, 1, 1], fpn_channels=16),
        optim=OptimConfig(epochs=epochs, batch_size=4, warmup_iters=1),
        eval_every=1,
        threads=1,
    )


def test_training_smoke_resume_and_determinism(shared_data, tmp_path):
    from detection_training.train import train

    uodd = shared_data / "uodd"
    a = train(tiny_config(uodd, tmp_path / "a", 2), Path("."), log_fn=lambda m: None)
    out = tmp_path / "a" / "out"
    for f in ("last.pt", "best.pt", "train_log.json", "curves.png"):
        assert (out / f).is_file(), f
    log = json.loads((out / "train_log.json").read_text())
    assert [r["epoch"] for r in log] == [1, 2] and all(np.isfinite(r["loss"]) for r in log)
    assert set(a["val"]["per_class"]) == set(CLASSES)
    # same config interrupted after epoch 1, then resumed: identical losses to the uninterrupted run
    train(tiny_config(uodd, tmp_path / "b", 2), Path("."), log_fn=lambda m: None, stop_after_epoch=1)
    assert len(json.loads((tmp_path / "b" / "out" / "train_log.json").read_text())) == 1
    messages = []
    train(tiny_config(uodd, tmp_path / "b", 2), Path("."), log_fn=messages.append)
    assert any("resumed" in m for m in messages)
    log_b = json.loads((tmp_path / "b" / "out" / "train_log.json").read_text())
    assert [r["loss"] for r in log_b] == pytest.approx([r["loss"] for r in log], rel=1e-5)
    model, cfg = load_checkpoint(out / "best.pt")
    assert cfg["model"]["input_width"] == 128


def test_config_is_strict(tmp_path):
    from hybrid_vio.config import load_config

    cfg = load_config(REPO / "configs" / "train" / "detector.yaml", DetectorTrainConfig)
    assert cfg.class_names == CLASSES
    bad = tmp_path / "bad.yaml"
    bad.write_text((REPO / "configs" / "train" / "detector.yaml").read_text().replace("hflip:", "hflipp:"))
    with pytest.raises(ConfigError, match="augment.hflipp"):
        load_config(bad, DetectorTrainConfig)
    bad.write_text((REPO / "configs" / "train" / "detector.yaml").read_text().replace("input_width: 256", "input_width: 250"))
    with pytest.raises(ConfigError, match="multiples of 32"):
        load_config(bad, DetectorTrainConfig)


def test_assignment_positive_inside_centre_and_level():
    pts, strides = points(96, 128)
    lo = torch.tensor([0.0, 32.0, 64.0])[(torch.log2(strides).long() - 3)]
    hi = torch.tensor([32.0, 64.0, 1e5])[(torch.log2(strides).long() - 3)]
    boxes = torch.tensor([[20.0, 20.0, 52.0, 44.0]])  # 32 x 24: largest centre distance <= 16 -> stride 8
    cls, tgt = assign(pts, strides, lo, hi, boxes, torch.tensor([2]), radius=1.5)
    pos = cls >= 0
    assert pos.sum() >= 4 and (cls[pos] == 2).all() and (strides[pos] == 8).all()
    cx, cy = pts[pos, 0], pts[pos, 1]
    assert ((cx - 36).abs() < 12).all() and ((cy - 32).abs() < 12).all()
    assert torch.equal(tgt[pos][0], boxes[0])


def test_coco_map_perfect_and_shifted(shared_data):
    from hybrid_vio.eval.detection_metrics import DetectionRecord, coco_map, load_coco_ground_truth

    gt = load_coco_ground_truth(shared_data / "uodd" / "annotations" / "instances_val.json")
    ids = sorted(gt.getImgIds())[:10]
    anns = gt.loadAnns(gt.getAnnIds(imgIds=ids))
    perfect = [
        DetectionRecord(
            a["image_id"], a["category_id"], 0.9, (a["bbox"][0], a["bbox"][1], a["bbox"][0] + a["bbox"][2], a["bbox"][1] + a["bbox"][3])
        )
        for a in anns
    ]
    r = coco_map(gt, perfect, ids)
    assert r["map50"] == pytest.approx(1.0) and r["map50_95"] == pytest.approx(1.0)
    # boxes shifted by 60 % of their width: IoU < 0.5, so nothing matches at 0.5
    shifted = [
        dataclasses.replace(
            d,
            box_xyxy=(
                d.box_xyxy[0] + 0.6 * (d.box_xyxy[2] - d.box_xyxy[0]),
                d.box_xyxy[1],
                d.box_xyxy[2] + 0.6 * (d.box_xyxy[2] - d.box_xyxy[0]),
                d.box_xyxy[3],
            ),
        )
        for d in perfect
    ]
    assert coco_map(gt, shifted, ids)["map50"] < 0.05


def _ort_reference(path: Path, tensor: np.ndarray) -> np.ndarray:
    import onnxruntime as ort

    s = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return s.run(None, {"image": tensor})[0]


def test_parity_torch_onnxruntime_cpp(seeded_onnx, native):
    path, model = seeded_onnx
    det = native.Detector(str(path), score_threshold=0.05)
    x, scale = det.preprocess(render_seafloor(1))
    with torch.no_grad():
        y_torch = model(torch.from_numpy(x)).numpy()
    y_ort = _ort_reference(path, x)
    y_cpp = det.infer(x)
    np.testing.assert_allclose(y_ort, y_torch, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(y_cpp, y_ort, rtol=1e-5, atol=1e-5)


def _compare_detections(cpp, ref):
    boxes, scores, classes = ref
    assert len(cpp) == len(scores) > 0
    for d, b, s, c in zip(cpp, boxes, scores, classes):
        assert d.class_id == c and d.class_name == CLASSES[c]
        assert abs(d.score - s) < SCORE_TOL
        np.testing.assert_allclose(d.box_px, b, atol=BOX_TOL_PX)


def _shipped_or_skip() -> Path:
    if not SHIPPED.is_file():
        pytest.fail(f"the shipped detector {SHIPPED} is missing")
    return SHIPPED


def test_cpp_detections_equal_numpy_reference(native, shared_data):
    import cv2

    path = _shipped_or_skip()
    det = native.Detector(str(path), score_threshold=0.05)
    w, h = det.input_size
    pts = grid_points(h, w)
    val = sorted((shared_data / "uodd" / "val").glob("*.jpg"))[:3]
    images = [cv2.imread(str(p)) for p in val] + [render_seafloor(2)]
    for img in images:
        x, scale = det.preprocess(img)
        ref = decode(_ort_reference(path, x)[0], pts, scale, img.shape[1], img.shape[0], DecodeParams(score_threshold=0.05))
        _compare_detections(det.detect(img), ref)


def test_cpp_preprocessing_matches_python_letterbox(native, shared_data):
    import cv2

    from detection_training.data import letterbox

    det = native.Detector(str(_shipped_or_skip()))
    w, h = det.input_size
    for p in sorted((shared_data / "uodd" / "val").glob("*.jpg"))[:3]:
        img = cv2.imread(str(p))
        x_cpp, s_cpp = det.preprocess(img)
        lb, s_py = letterbox(img, w, h)
        x_py = lb.transpose(2, 0, 1)[None].astype(np.float32) / 255.0
        assert s_cpp == pytest.approx(s_py)
        # OpenCV 4.6 (C++) and the wheel's OpenCV resize agree to one grey level
        assert np.abs(x_cpp - x_py).max() <= 1.0 / 255 + 1e-6


def _edit_contract(src: Path, dst: Path, edit) -> Path:
    m = onnx.load(str(src))
    for p in m.metadata_props:
        if p.key == CONTRACT_KEY:
            c = json.loads(p.value)
            edit(c)
            p.value = json.dumps(c)
    onnx.save(m, str(dst))
    return dst


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda c: c["class_names"].append("starfish"), "class_names"),
        (lambda c: c["inputs"][0].__setitem__("shape", [1, 3, 320, 320]), "inputs[0].shape"),
        (lambda c: c["extra"].pop("strides"), "extra.strides"),
        (lambda c: c["extra"].__setitem__("strides", [8, 16]), "outputs[0].shape"),
        (lambda c: c["extra"].__setitem__("layout", "xyxy"), "extra.layout"),
        (lambda c: c.__setitem__("model_kind", "reliability_net"), "model_kind"),
        (lambda c: c["normalisation"].__setitem__("std", [1.0, 0.0, 1.0]), "normalisation.std"),
    ],
)
def test_mismatched_contract_is_refused_naming_the_field(seeded_onnx, native, tmp_path, edit, field):
    path, _ = seeded_onnx
    bad = _edit_contract(path, tmp_path / "bad.onnx", edit)
    import re

    with pytest.raises(ModelError, match=re.escape(f"contract field '{field}'")):
        native.Detector(str(bad))


def test_corrupt_file_is_refused(native, tmp_path):
    bad = tmp_path / "corrupt.onnx"
    bad.write_bytes(SHIPPED.read_bytes()[:5000] if SHIPPED.is_file() else b"\x08\x07garbage")
    with pytest.raises(ModelError, match="corrupt.onnx"):
        native.Detector(str(bad))


def test_eval_detector_cli_handler(shared_data, tmp_path, capsys):
    import argparse

    from hybrid_vio.cli.eval_detector import run_eval_detector

    uodd = shared_data / "uodd"
    out = tmp_path / "report.json"
    args = argparse.Namespace(
        model=str(_shipped_or_skip()),
        images=str(uodd / "val"),
        annotations=str(uodd / "annotations" / "instances_val.json"),
        json=str(out),
        max_images=6,
    )
    assert run_eval_detector(args) == 0
    report = json.loads(out.read_text())
    assert report["n_images"] == 6 and 0.0 <= report["map50_95"] <= report["map50"] <= 1.0
    assert set(report["per_class"]) == set(CLASSES)
    assert report["n_detections"] > 0


def test_train_command_is_discovered():
    from hybrid_vio.cli.main import build_parser

    args = build_parser().parse_args(["train", "detector", "--config", "configs/train/detector.yaml"])
    assert args.handler.__name__ == "run_train_detector"
    args = build_parser().parse_args(["export", "detector", "--checkpoint", "x.pt", "--out", "y.onnx"])
    assert args.handler.__name__ == "run_detector"
