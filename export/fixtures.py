"""Writes the fixtures of the C++ ONNX parity tests (runtime_cpp/tests/test_onnx_parity.cpp).

    python -m export.fixtures OUT_DIR

A seeded ReliabilityNet is exported; one random input is run through torch and through
onnxruntime-Python, and both outputs are saved beside the model for the C++ side to match.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch

from export.contract import CONTRACT_KEY
from export.reliability import INPUT_NAME, export_reliability_net
from reliability_net.model import EVIDENCE_FEATURES, ReliabilityNet


def write_fixtures(out_dir: Path, seed: int = 7, n_rows: int = 64) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    model = ReliabilityNet()
    n = len(EVIDENCE_FEATURES)
    model.set_normalisation(torch.linspace(0.1, 2.0, n), torch.linspace(0.5, 3.0, n))
    model_path = out_dir / "reliability_net.onnx"
    export_reliability_net(model, model_path, model_version="fixture-seed-7")

    rng = np.random.default_rng(seed)
    x = rng.normal(1.0, 2.0, size=(n_rows, n)).astype(np.float32)
    with torch.no_grad():
        y_torch = model(torch.from_numpy(x)).numpy()
    session = ort.InferenceSession(str(model_path), providers=["CPUExecutionProvider"])
    (y_ort,) = session.run(None, {INPUT_NAME: x})

    x.tofile(out_dir / "input.f32")
    y_torch.astype(np.float32).tofile(out_dir / "torch.f32")
    y_ort.astype(np.float32).tofile(out_dir / "ort_python.f32")
    (out_dir / "shapes.json").write_text(json.dumps({"input": list(x.shape), "output": list(y_torch.shape)}))

    # The same graph with its contract stripped, for the refusal test.
    bare = onnx.load(str(model_path))
    kept = [p for p in bare.metadata_props if p.key != CONTRACT_KEY]
    del bare.metadata_props[:]
    bare.metadata_props.extend(kept)
    onnx.save(bare, str(out_dir / "no_contract.onnx"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m export.fixtures OUT_DIR")
    write_fixtures(Path(sys.argv[1]))
