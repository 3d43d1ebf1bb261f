"""Lamp-lit colours in training (hybrid_vio.splat.train): a view sees ``colours + lamp_colours *
E(view)``; the gradients the trainer chains through the C++ backward equal autograd through the
torch twin, and densification carries the per-Gaussian extras with their Gaussians."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from hybrid_vio.splat import torch_ref
from hybrid_vio.splat.camera import PinholeCamera
from hybrid_vio.splat.densify import densify_and_prune
from hybrid_vio.splat.loss import loss_m10
from hybrid_vio.splat.train import Adam, TrainConfig, View, _lrs, step_loss


def _scene(n=60, seed=0):
    rng = np.random.default_rng(seed)
    p = {
        "means": np.c_[rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(0.6, 1.4, n)],
        "log_scales": np.log(rng.uniform(0.02, 0.08, (n, 3))),
        "quats": rng.normal(size=(n, 4)),
        "opacity_logits": rng.normal(0.5, 1.5, n),
        "colours": rng.uniform(0, 0.5, (n, 3)),
        "lamp_colours": rng.uniform(0, 0.8, (n, 3)),
        "normals": np.tile([0.0, 0.0, -1.0], (n, 1)),
    }
    cam = PinholeCamera(40, 32, 45.0, 45.0, 20.0, 16.0, Rotation.from_rotvec(rng.normal(0, 0.1, 3)).as_matrix(), np.zeros(3))
    target = rng.uniform(0, 1, (32, 40, 3))

    def lamp_fn(means, normals):  # an inverse-square light at the camera, Lambert on the normals
        r = np.linalg.norm(means, axis=1)
        return (np.maximum(-(means / r[:, None] * normals).sum(1), 0) / r**2)[:, None] * [1.0, 0.9, 0.8]

    return p, View("v", cam, target, None, lamp_fn), rng


def test_lamp_colour_gradients_match_autograd_through_the_twin():
    p, view, _ = _scene()
    loss, g = step_loss(p, view, TrainConfig(threads=2))
    tp = {k: torch.tensor(p[k], requires_grad=True) for k in ("means", "log_scales", "quats", "opacity_logits", "colours", "lamp_colours")}
    e = torch.from_numpy(view.lamp_fn(p["means"], p["normals"]))
    img = torch_ref.render({**tp, "colours": tp["colours"] + tp["lamp_colours"] * e}, view.cam, (0.0, 0.0, 0.0))
    ref = loss_m10(img.float(), torch.from_numpy(view.target).float(), None)
    ref.backward()
    assert abs(float(ref.detach()) - loss) < 1e-5
    for k in ("colours", "lamp_colours", "opacity_logits"):
        a, b = g[k], tp[k].grad.numpy()
        assert np.abs(a - b).max() <= 1e-3 * np.abs(b).max(), k
    assert np.abs(g["lamp_colours"]).max() > 0


def test_densify_carries_the_extras_with_their_gaussians():
    p, view, rng = _scene(80, 1)
    p["normals"] = rng.normal(size=(80, 3))
    cfg = TrainConfig(grad_threshold_px=0.0, max_gaussians=200)
    adam = Adam(_lrs(cfg, 1.0, 0.0))
    _, g = step_loss(p, view, cfg)
    adam.step(p, g)
    rows = {tuple(np.r_[p["colours"][i], p["lamp_colours"][i], p["normals"][i]]) for i in range(80)}
    out = densify_and_prune(p, np.ones(80), np.ones(80), 1.0, cfg, rng, adam)
    n = len(out["means"])
    assert n > 80 and all(len(v) == n for v in out.values())
    assert all(len(adam.m[k]) == n for k in adam.m)
    for i in range(n):
        assert tuple(np.r_[out["colours"][i], out["lamp_colours"][i], out["normals"][i]]) in rows
