"""Export of reliability_net to ONNX with its contract."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import torch

from export.contract import ModelContract, TensorSpec, attach_contract
from reliability_net.model import EVIDENCE_FEATURES, ReliabilityNet

INPUT_NAME = "evidence"
OUTPUT_NAME = "weight"
OPSET = 17


def export_reliability_net(
    model: ReliabilityNet, out_path: str | Path, model_version: str, trained_on: dict | None = None, weight_scale: str = "fixed"
) -> ModelContract:
    """Writes ``out_path`` atomically (temporary name, then rename) and returns its contract;
    ``trained_on`` (simulator, scenes, seeds) goes into ``extra.trained_on``; ``weight_scale``
    says where sigma_ref came from ("handmade": calibrate_weight_scale, "fixed": given)."""
    if weight_scale not in ("fixed", "handmade"):
        raise ValueError(f"weight_scale must be 'fixed' or 'handmade', got {weight_scale!r}")
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval()
    n = len(EVIDENCE_FEATURES)
    contract = ModelContract(
        model_kind="reliability_net",
        model_version=model_version,
        inputs=[TensorSpec(INPUT_NAME, [-1, n])],
        outputs=[TensorSpec(OUTPUT_NAME, [-1, 1])],
        extra={
            "evidence_features": list(EVIDENCE_FEATURES),
            "w_min": model.w_min,
            "sigma_ref_px": round(float(torch.exp(0.5 * model.log_var_ref)), 9),
            "weight_scale": weight_scale,
            "output": "w = clamp(sigma_ref^2 / sigma^2, w_min, 1)",
            "note": "raw evidence in; log1p and standardisation are inside the graph",
            "trained_on": trained_on or {},
        },
    )
    fd, tmp = tempfile.mkstemp(suffix=".onnx", dir=out_path.parent)
    os.close(fd)
    try:
        with torch.no_grad():
            torch.onnx.export(
                model,
                (torch.zeros(4, n),),
                tmp,
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                dynamic_axes={INPUT_NAME: {0: "n"}, OUTPUT_NAME: {0: "n"}},
                opset_version=OPSET,
                dynamo=False,
            )
        attach_contract(tmp, contract)
        os.replace(tmp, out_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return contract
