"""The C++ Gaussian rasteriser against its torch twin: forward to 1e-5, every parameter's
gradient to 1e-4 relative (autograd through the twin vs the hand-written backward), on small
random scenes that exercise culling, opacity clamping and early termination."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from hybrid_vio.splat import native, torch_ref
from hybrid_vio.splat.camera import PinholeCamera
from hybrid_vio.splat.native import PARAM_KEYS


def _scene(n, seed, opacity_mean=0.0):
    rng = np.random.default_rng(seed)
    p = {
        "means": np.c_[rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(-0.2, 2.0, n)],  # some behind the camera
        "log_scales": np.log(rng.uniform(0.01, 0.15, (n, 3))),
        "quats": rng.normal(size=(n, 4)),
        "opacity_logits": rng.normal(opacity_mean, 2.5, n),
        "colours": rng.uniform(0, 1, (n, 3)),
    }
    R = Rotation.from_rotvec(rng.normal(0, 0.15, 3)).as_matrix()
    cam = PinholeCamera(45, 38, 55.0, 57.0, 22.0, 18.5, R, rng.normal(0, 0.03, 3) + [0, 0, 0.3])
    return p, cam, rng


@pytest.mark.parametrize("n,seed,op", [(30, 0, 0.0), (200, 1, 3.0), (120, 2, -1.0)])
def test_cpp_matches_torch_twin(n, seed, op):
    p, cam, rng = _scene(n, seed, op)
    bg = (0.1, 0.25, 0.4)
    img, state = native.render(p, cam, bg, threads=2)
    tp = {k: torch.tensor(v, requires_grad=True) for k, v in p.items()}
    ref = torch_ref.render(tp, cam, bg)
    assert np.abs(ref.detach().numpy() - img).max() < 1e-5
    assert (np.asarray(state.radius) > 0).sum() > n // 4  # the scene is mostly visible
    w = rng.normal(size=img.shape)
    (ref * torch.from_numpy(w)).sum().backward()
    g = native.backward(state, w)
    for k in PARAM_KEYS:
        a, b = g[k], tp[k].grad.numpy()
        assert np.abs(a - b).max() <= 1e-4 * np.abs(b).max(), k


def test_threads_do_not_change_the_result():
    p, cam, rng = _scene(150, 3, 1.0)
    a, sa = native.render(p, cam, threads=1)
    b, sb = native.render(p, cam, threads=3)
    assert np.array_equal(a, b)
    w = rng.normal(size=a.shape)
    ga, gb = native.backward(sa, w), native.backward(sb, w)
    for k in PARAM_KEYS:
        assert np.allclose(ga[k], gb[k], rtol=1e-12, atol=1e-12), k


def test_bad_shapes_are_named():
    p, cam, _ = _scene(10, 4)
    p["colours"] = p["colours"][:, :2]
    with pytest.raises(Exception, match="colours"):
        native.render(p, cam)
