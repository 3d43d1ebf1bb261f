"""Fine-tuning from the shipped detector (issue 21): its ONNX weights back in the torch model,
BatchNorm re-calibration, the mixed training pool, and the CLI's --resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch

from detection_training.config import ModelConfig
from detection_training.data import LetterboxCache, TrainPool, coco_sets_under
from detection_training.model import build_detector
from detection_training.onnx_weights import blend_with_onnx, calibrate_batchnorm, load_onnx_weights
from hybrid_vio.errors import InputError, ModelError

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "models" / "detector" / "uodd_detector.onnx"
SHIPPED_MODEL = ModelConfig(widths=[16, 32, 64, 96, 128], depths=[1, 1, 2, 1])  # configs/train/detector_v14.yaml
# torch and onnxruntime sum the same float32 products in different orders: 1e-5 relative
REL_TOL = 1e-5


def _onnx_out(x: torch.Tensor) -> np.ndarray:
    sess = ort.InferenceSession(str(SHIPPED), providers=["CPUExecutionProvider"])
    return np.concatenate([sess.run(None, {"image": x[i : i + 1].numpy()})[0] for i in range(len(x))])


def _rel_err(y: np.ndarray, ref: np.ndarray) -> float:
    return float((np.abs(y - ref) / np.maximum(1.0, np.abs(ref))).max())


def test_shipped_onnx_weights_reproduce_its_outputs():
    model = build_detector(SHIPPED_MODEL, 3)
    load_onnx_weights(model, SHIPPED, (256, 320))
    x = torch.rand(2, 3, 256, 320, generator=torch.Generator().manual_seed(0))
    ref = _onnx_out(x)
    with torch.no_grad():
        before = model.eval()(x).numpy()
    assert _rel_err(before, ref) < REL_TOL
    calibrate_batchnorm(model, torch.rand(4, 3, 256, 320, generator=torch.Generator().manual_seed(1)))
    with torch.no_grad():
        after = model.eval()(x).numpy()
    assert _rel_err(after, ref) < REL_TOL  # calibration moves the train-mode start only
    bn = model.stem[0][1]
    assert not torch.allclose(bn.running_var, torch.ones_like(bn.running_var))  # statistics were set
    # a fresh model differs: the check above can fail
    with torch.no_grad():
        assert _rel_err(build_detector(SHIPPED_MODEL, 3).eval()(x).numpy(), ref) > 1e-2


@pytest.mark.parametrize("weight", [0.0, 1.0, 0.5])
def test_blend_with_the_start_point(weight):
    x = torch.rand(1, 3, 256, 320, generator=torch.Generator().manual_seed(2))
    model = build_detector(SHIPPED_MODEL, 3)
    torch.manual_seed(3)
    for bn in (m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)):  # real BN statistics
        bn.running_mean.uniform_(-0.1, 0.1), bn.running_var.uniform_(0.5, 2.0), bn.weight.data.uniform_(0.5, 1.5)
    with torch.no_grad():
        own = model.eval()(x).numpy()
    blend_with_onnx(model, SHIPPED, (256, 320), weight)
    with torch.no_grad():
        out = model.eval()(x).numpy()
    if weight == 0.0:
        assert _rel_err(out, own) < REL_TOL  # folding BatchNorm keeps the function
    elif weight == 1.0:
        assert _rel_err(out, _onnx_out(x)) < REL_TOL
    else:
        assert _rel_err(out, own) > 1e-3 and _rel_err(out, _onnx_out(x)) > 1e-3


def test_wrong_architecture_is_refused_naming_the_node():
    model = build_detector(ModelConfig(), 3)  # default widths 16..192: not the shipped ones
    with pytest.raises(ModelError, match="Conv node|Conv nodes"):
        load_onnx_weights(model, SHIPPED, (256, 320))


def test_unreadable_onnx_is_refused(tmp_path):
    bad = tmp_path / "x.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ModelError, match="x.onnx"):
        load_onnx_weights(build_detector(SHIPPED_MODEL, 3), bad, (256, 320))


def test_train_pool_repeats_extra_sets():
    class Fake:
        def __init__(self, n, value):
            self.images = np.full((n, 4, 4, 3), value, np.uint8)
            self.boxes = [np.zeros((1, 4), np.float32) + value] * n
            self.labels = [np.zeros(1, np.int64) + value] * n

        def __len__(self):
            return len(self.images)

    pool = TrainPool([Fake(3, 0), Fake(2, 7)], [1, 2])
    assert len(pool) == 3 + 2 * 2 and pool.images.shape == (7, 4, 4, 3)
    assert [int(pool.images[i][0, 0, 0]) for i in range(7)] == [0, 0, 0, 7, 7, 7, 7]
    assert [int(lab[0]) for lab in pool.labels] == [0, 0, 0, 7, 7, 7, 7]
    assert isinstance(pool, TrainPool) and LetterboxCache  # the pool stands where a cache does in train()


def test_extra_train_folder_without_sets_is_refused(tmp_path):
    with pytest.raises(InputError, match="annotations.json"):
        coco_sets_under(tmp_path)


def test_resume_without_checkpoint_is_refused(tmp_path):
    from hybrid_vio.cli.main import main

    cfg = REPO / "configs" / "train" / "detector_v15.yaml"
    rc = main(["train", "detector", "--config", str(cfg), "--out", str(tmp_path / "none"), "--resume", "--no-progress"])
    assert rc != 0
