"""Export of the species detector to ONNX with its contract (export/CONTRACT.md, "detector")."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import torch

from detection_training.config import ModelConfig
from detection_training.data import PAD_VALUE
from detection_training.model import STRIDES, Detector, build_detector
from detection_training.train import MEAN, STD
from export.contract import ModelContract, TensorSpec, attach_contract
from hybrid_vio.config import from_mapping
from hybrid_vio.errors import ModelError

INPUT_NAME = "image"
OUTPUT_NAME = "pred"
OPSET = 17
LAYOUT = "ltrb_px,centerness_logit,class_logits"


def detector_contract(class_names: list[str], input_w: int, input_h: int, model_version: str) -> ModelContract:
    n = sum((input_h // s) * (input_w // s) for s in STRIDES)
    return ModelContract(
        model_kind="detector",
        model_version=model_version,
        inputs=[TensorSpec(INPUT_NAME, [1, 3, input_h, input_w])],
        outputs=[TensorSpec(OUTPUT_NAME, [1, n, 5 + len(class_names)])],
        class_names=list(class_names),
        normalisation={"mean": list(MEAN), "std": list(STD)},
        extra={
            "layout": LAYOUT,
            "strides": list(STRIDES),
            "input_scale": 1.0 / 255.0,
            "pad_value": PAD_VALUE,
            "colour_order": "RGB",
            "letterbox": "top-left anchored, aspect kept, scale = min(W / w, H / h), INTER_AREA when shrinking",
            "points": "row r of level stride s at ((i + 0.5) s, (j + 0.5) s), levels in stride order, row-major",
            "score": "sqrt(sigmoid(class_logit) * sigmoid(centerness_logit))",
        },
    )


def load_checkpoint(path: str | Path) -> tuple[Detector, dict]:
    """A detector from a training checkpoint (best.pt: EMA weights; last.pt: its 'ema' entry);
    the architecture comes from the config stored in the checkpoint."""
    try:
        state = torch.load(str(path), map_location="cpu", weights_only=True)
        cfg = json.loads(state["config"])
        weights = state["ema"] if "ema" in state else state["model"]
    except Exception as exc:  # torch raises UnpicklingError, RuntimeError, OSError; KeyError, JSON errors
        raise ModelError(f"{path}: not a detector training checkpoint ({type(exc).__name__}: {exc})") from None
    model_cfg = from_mapping(cfg["model"], ModelConfig, source=f"{path}:config.model")
    model = build_detector(model_cfg, len(cfg["class_names"]))
    try:
        model.load_state_dict(weights)
    except RuntimeError as exc:
        raise ModelError(f"{path}: weights do not fit the stored config ({exc})") from None
    return model.eval(), cfg


def export_detector(
    model: Detector, out_path: str | Path, class_names: list[str], input_w: int, input_h: int, model_version: str
) -> ModelContract:
    """Writes ``out_path`` atomically and returns its contract."""
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval()
    contract = detector_contract(class_names, input_w, input_h, model_version)
    fd, tmp = tempfile.mkstemp(suffix=".onnx", dir=out_path.parent)
    os.close(fd)
    try:
        with torch.no_grad():
            torch.onnx.export(
                model,
                (torch.zeros(1, 3, input_h, input_w),),
                tmp,
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                opset_version=OPSET,
                dynamo=False,
            )
        attach_contract(tmp, contract)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a shipped model is readable by all
        os.replace(tmp, out_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return contract
