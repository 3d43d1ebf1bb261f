"""Adaptive density control of the 3DGS paper (Kerbl et al. 2023, section 5.2): Gaussians whose
average screen-space positional gradient is large are cloned (small ones: under-reconstructed
regions) or split in two with scales / 1.6 (large ones: over-reconstructed); transparent ones
and ones larger than a tenth of the scene are pruned."""

from __future__ import annotations

import numpy as np

SPLIT_SHRINK = 1.6


def _rot_np(q: np.ndarray) -> np.ndarray:
    """[N, 4] wxyz -> [N, 3, 3], the torch twin's rule (float64 kept)."""
    import torch

    from hybrid_vio.splat.torch_ref import quat_to_rot

    return quat_to_rot(torch.from_numpy(np.ascontiguousarray(q, dtype=np.float64))).numpy()


def densify_and_prune(p: dict, grad_sum: np.ndarray, grad_count: np.ndarray, extent_m: float, cfg, rng: np.random.Generator, adam) -> dict:
    """Returns the new parameter dict (and updates ``adam``'s moments to match)."""
    n = len(p["means"])
    avg = np.where(grad_count > 0, grad_sum / np.maximum(grad_count, 1), 0.0)
    big = np.exp(p["log_scales"]).max(1) > cfg.percent_dense * extent_m
    hot = avg >= cfg.grad_threshold_px
    room = max(cfg.max_gaussians - n, 0)
    hot_idx = np.flatnonzero(hot)
    if len(hot_idx) > room:  # the CPU budget: the hottest first
        hot_idx = hot_idx[np.argsort(-avg[hot_idx])[:room]]
        hot = np.zeros(n, bool)
        hot[hot_idx] = True
    clone = hot & ~big
    split = hot & big
    keys = list(p)  # the rasteriser's parameters and any per-Gaussian extras (lamp colours, normals)
    new = {k: [p[k][clone]] for k in keys}
    if split.any():
        s = np.exp(p["log_scales"][split])
        R = _rot_np(p["quats"][split])
        for _ in range(2):
            offs = np.einsum("nij,nj->ni", R, rng.normal(size=s.shape) * s)
            new["means"].append(p["means"][split] + offs)
            new["log_scales"].append(p["log_scales"][split] - np.log(SPLIT_SHRINK))
            for k in keys:
                if k not in ("means", "log_scales"):
                    new[k].append(p[k][split])
    extra = {k: np.concatenate(v) for k, v in new.items()}
    opacity = 1 / (1 + np.exp(-p["opacity_logits"]))
    keep = ~split & (opacity >= cfg.min_opacity) & (np.exp(p["log_scales"]).max(1) <= 0.1 * extent_m)
    out = {k: np.concatenate([p[k][keep], extra[k]]) for k in keys}
    adam.select(keep, extra)
    return out
