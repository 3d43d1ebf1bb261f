"""Export writes the contract; the C++ runtime checks it; torch, ORT-Python and C++ agree."""

from __future__ import annotations

import numpy as np
import onnxruntime as ort
import pytest
import torch

from export.contract import read_contract
from export.reliability import INPUT_NAME, export_reliability_net
from hybrid_vio.errors import ModelError
from hybrid_vio.runtime import native
from reliability_net.model import EVIDENCE_FEATURES, ReliabilityNet


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    torch.manual_seed(11)
    model = ReliabilityNet()
    model.set_normalisation(torch.arange(len(EVIDENCE_FEATURES), dtype=torch.float32), torch.full((len(EVIDENCE_FEATURES),), 2.0))
    path = tmp_path_factory.mktemp("m") / "rel.onnx"
    export_reliability_net(model, path, model_version="test")
    return model, path


def test_contract_is_in_metadata(exported):
    _, path = exported
    c = read_contract(path)
    assert c["model_kind"] == "reliability_net"
    assert c["inputs"][0] == {"name": INPUT_NAME, "shape": [-1, len(EVIDENCE_FEATURES)], "dtype": "float32"}
    assert c["extra"]["evidence_features"] == list(EVIDENCE_FEATURES)


def test_torch_ort_python_and_cpp_agree(exported):
    model, path = exported
    x = np.random.default_rng(0).normal(0, 3, size=(33, len(EVIDENCE_FEATURES))).astype(np.float32)
    with torch.no_grad():
        y_torch = model(torch.from_numpy(x)).numpy()
    (y_ort,) = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {INPUT_NAME: x})
    (y_cpp,) = native.OnnxModel(str(path), "reliability_net").run([x])
    np.testing.assert_allclose(y_ort, y_torch, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(y_cpp, y_ort, atol=1e-6, rtol=1e-6)
    assert y_cpp.min() >= model.w_min - 1e-6 and y_cpp.max() <= 1.0


def test_corrupt_model_refused_by_python_and_cpp(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"\x00garbage" * 10)
    with pytest.raises(ModelError, match="bad.onnx"):
        read_contract(bad)
    with pytest.raises(ModelError, match="bad.onnx"):
        native.OnnxModel(str(bad), "reliability_net")


def test_wrong_kind_refused(exported):
    _, path = exported
    with pytest.raises(ModelError, match="model_kind"):
        native.OnnxModel(str(path), "detector")
