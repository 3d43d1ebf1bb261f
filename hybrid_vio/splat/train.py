"""Fitting Gaussians to posed images: M10 loss (torch, on the C++ render), Adam, and the 3DGS
paper's adaptive density control (clone small / split large Gaussians with large screen-space
gradients, prune transparent or huge ones), with budgets scaled to a CPU."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from hybrid_vio.splat import native
from hybrid_vio.splat.camera import PinholeCamera
from hybrid_vio.splat.loss import loss_m10

C0 = 0.28209479177387814  # the degree-0 spherical harmonic: PLY f_dc = (rgb - 0.5) / C0


@dataclass
class View:
    name: str
    cam: PinholeCamera
    target: np.ndarray  # [H, W, 3] linear radiance
    mask: np.ndarray | None = None  # [H, W] bool: pixels that count in the loss
    # the vehicle's lamps in this view: (means_w [N, 3], normals_w [N, 3]) -> irradiance [N, 3];
    # None: the light does not move with the camera (colours alone)
    lamp_fn: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None


@dataclass
class TrainConfig:
    iters: int = 1500
    lr_means: float = 1.6e-4  # x scene extent, decays exponentially to 1 % (3DGS)
    lr_log_scales: float = 0.005
    lr_quats: float = 0.001
    lr_opacity_logits: float = 0.05
    lr_colours: float = 0.01
    lr_lamp_colours: float = 0.01
    densify_from: int = 100
    densify_until_frac: float = 0.6
    densify_every: int = 100
    # mean |dL/d mean2d| (per pixel) that triggers clone/split: the paper's 0.0002 in NDC units
    # for 800 px images and a loss averaged over 640k pixels, rescaled to ~100 px crops of ~5k
    # masked pixels (x 2/800 for NDC -> px, x 128 for the fewer pixels)
    grad_threshold_px: float = 6e-5
    percent_dense: float = 0.01  # of the extent: larger Gaussians split, smaller clone
    max_gaussians: int = 12000
    min_opacity: float = 0.005
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    threads: int = 0
    seed: int = 0
    time_budget_s: float = 1e9


def init_gaussians(
    points: np.ndarray,
    colours: np.ndarray,
    scale_m: np.ndarray,
    normals: np.ndarray | None = None,
    lamp_irradiance: np.ndarray | None = None,
) -> dict:
    """Isotropic Gaussians at points [N, 3] with colours [N, 3] and radii [N] (metres).

    With ``normals`` [N, 3] and the lamps' ``lamp_irradiance`` [N, 3] in the view each point
    came from, the colour is split in two: ``colours`` (what the light fixed to the scene gives)
    and ``lamp_colours`` (the albedo the lamps' irradiance multiplies), half of it each at init;
    a view then sees ``colours + lamp_colours * E_lamps(view)`` (:func:`view_colours`)."""
    n = len(points)
    c = np.clip(np.asarray(colours, np.float64), 0, 1)
    p = {
        "means": np.asarray(points, np.float64).copy(),
        "log_scales": np.repeat(np.log(np.maximum(scale_m, 1e-4))[:, None], 3, 1),
        "quats": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        "opacity_logits": np.full(n, np.log(0.1 / 0.9)),
        "colours": c.copy(),
    }
    if normals is not None and lamp_irradiance is not None:
        p["colours"] = 0.5 * c
        p["lamp_colours"] = np.clip(0.5 * c / np.maximum(lamp_irradiance, 0.05), 0, 4)
        p["normals"] = np.asarray(normals, np.float64).copy()  # fixed: from the depth maps
    return p


def view_colours(p: dict, view: View) -> tuple[np.ndarray, np.ndarray | None]:
    """The Gaussians' colours as ``view`` sees them, and the lamps' irradiance used (or None).
    The irradiance is held constant in the gradient (its dependence on the means is ignored)."""
    if view.lamp_fn is None or "lamp_colours" not in p:
        return p["colours"], None
    e = view.lamp_fn(p["means"], p["normals"])
    return p["colours"] + p["lamp_colours"] * e, e


class Adam:
    def __init__(self, lrs: dict, b1: float = 0.9, b2: float = 0.999, eps: float = 1e-15) -> None:
        self.lrs, self.b1, self.b2, self.eps = dict(lrs), b1, b2, eps
        self.m: dict = {}
        self.v: dict = {}
        self.t = 0

    def step(self, p: dict, g: dict) -> None:
        self.t += 1
        for k in self.lrs:
            if k not in p:
                continue
            m = self.m.setdefault(k, np.zeros_like(p[k]))
            v = self.v.setdefault(k, np.zeros_like(p[k]))
            m *= self.b1
            m += (1 - self.b1) * g[k]
            v *= self.b2
            v += (1 - self.b2) * g[k] ** 2
            mh = m / (1 - self.b1**self.t)
            vh = v / (1 - self.b2**self.t)
            p[k] -= self.lrs[k] * mh / (np.sqrt(vh) + self.eps)

    def select(self, keep: np.ndarray, extra: dict | None = None) -> None:
        """Rows ``keep`` survive; ``extra`` rows (new Gaussians) join with zero moments."""
        for st in (self.m, self.v):
            for k in list(st):
                rows = st[k][keep]
                if extra is not None:
                    rows = np.concatenate([rows, np.zeros((len(extra[k]),) + rows.shape[1:])])
                st[k] = rows


def step_loss(p: dict, view: View, cfg: TrainConfig) -> tuple[float, dict]:
    """One view: render (C++), M10 loss and its image gradient (torch), backward (C++)."""
    colours, e = view_colours(p, view)
    img, state = native.render({**p, "colours": colours}, view.cam, cfg.background, cfg.threads)
    # float32 for the loss: its image gradient needs no more, and float32 convolutions are
    # several times faster on the CPU
    x = torch.from_numpy(img.astype(np.float32)).requires_grad_(True)
    mask = None if view.mask is None else torch.from_numpy(view.mask)
    loss = loss_m10(x, torch.from_numpy(view.target.astype(np.float32)), mask)
    loss.backward()
    grads = native.backward(state, x.grad.numpy().astype(np.float64))
    if e is not None:
        grads["lamp_colours"] = grads["colours"] * e
    grads["radius"] = np.asarray(state.radius)
    return float(loss.detach()), grads


def _lrs(cfg: TrainConfig, extent_m: float, frac: float) -> dict:
    decay = 0.01**frac  # positions: exponential decay to 1 % over the run (3DGS)
    return {
        "means": cfg.lr_means * extent_m * decay,
        "log_scales": cfg.lr_log_scales,
        "quats": cfg.lr_quats,
        "opacity_logits": cfg.lr_opacity_logits,
        "colours": cfg.lr_colours,
        "lamp_colours": cfg.lr_lamp_colours,
    }


def fit(p: dict, views: list[View], extent_m: float, cfg: TrainConfig, log=None) -> tuple[dict, dict]:
    """Trains ``p`` on ``views``; returns (parameters, stats: iterations, seconds, losses)."""
    from hybrid_vio.splat.densify import densify_and_prune

    if not views:
        raise ValueError("splat fit: no training views")
    torch.set_num_threads(1)  # small convolutions: threads cost more than they give on a shared CPU
    rng = np.random.default_rng(cfg.seed)
    adam = Adam(_lrs(cfg, extent_m, 0.0))
    n = len(p["means"])
    grad_sum, grad_count = np.zeros(n), np.zeros(n)
    losses = []
    t0 = time.perf_counter()
    until = int(cfg.densify_until_frac * cfg.iters)
    it = 0
    for it in range(1, cfg.iters + 1):
        view = views[rng.integers(len(views))]
        loss, g = step_loss(p, view, cfg)
        adam.lrs = _lrs(cfg, extent_m, it / cfg.iters)
        adam.step(p, g)
        p["quats"] /= np.linalg.norm(p["quats"], axis=1, keepdims=True)  # keep the unit quaternion (M9)
        if "lamp_colours" in p:  # an albedo: no negative light
            np.maximum(p["lamp_colours"], 0.0, out=p["lamp_colours"])
        seen = g["radius"] > 0
        grad_sum[seen] += np.linalg.norm(g["mean2d"][seen], axis=1)
        grad_count[seen] += 1
        losses.append(loss)
        if cfg.densify_from <= it <= until and it % cfg.densify_every == 0:
            p = densify_and_prune(p, grad_sum, grad_count, extent_m, cfg, rng, adam)
            grad_sum, grad_count = np.zeros(len(p["means"])), np.zeros(len(p["means"]))
        if log is not None and it % 100 == 0:
            log(f"iter {it}: loss {np.mean(losses[-100:]):.4f}, {len(p['means'])} Gaussians, {time.perf_counter() - t0:.1f} s")
        if time.perf_counter() - t0 > cfg.time_budget_s:
            break
    return p, {
        "iterations": it,
        "train_s": time.perf_counter() - t0,
        "final_loss": float(np.mean(losses[-50:])),
        "gaussians": int(len(p["means"])),
    }
