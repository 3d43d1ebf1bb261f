"""Speed of the C++ Gaussian rasteriser (forward + backward) against its torch twin on the same
scene, and their agreement; prints the figures of docs/reconstruction.md.

    python bench/bench_splat.py [--gaussians 800] [--size 96] [--reps 5] [--threads 2]

Timings mean something only on a quiet machine (`uptime` load < 2.5 on 2 cores): it prints
the load beside them.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from hybrid_vio.splat import native, torch_ref
from hybrid_vio.splat.camera import PinholeCamera
from hybrid_vio.splat.native import PARAM_KEYS


def scene(n: int, size: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    p = {
        "means": np.c_[rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(0.9, 1.1, n)],
        "log_scales": np.log(rng.uniform(0.002, 0.01, (n, 3))),
        "quats": rng.normal(size=(n, 4)),
        "opacity_logits": rng.normal(0, 1.5, n),
        "colours": rng.uniform(0, 1, (n, 3)),
    }
    f = size * 4.6
    return p, PinholeCamera(size, size, f, f, size / 2 - 0.5, size / 2 - 0.5, np.eye(3), np.zeros(3)), rng


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaussians", type=int, default=800)
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    p, cam, rng = scene(a.gaussians, a.size)
    w = rng.normal(size=(a.size, a.size, 3))
    t0 = time.perf_counter()
    for _ in range(a.reps):
        img, st = native.render(p, cam, threads=a.threads)
        g = native.backward(st, w)
    t_cpp = (time.perf_counter() - t0) / a.reps
    t0 = time.perf_counter()
    for _ in range(a.reps):
        tp = {k: torch.tensor(v, requires_grad=True) for k, v in p.items()}
        ref = torch_ref.render(tp, cam)
        (ref * torch.from_numpy(w)).sum().backward()
    t_torch = (time.perf_counter() - t0) / a.reps
    fwd = float(np.abs(ref.detach().numpy() - img).max())
    grad = max(float(np.abs(g[k] - tp[k].grad.numpy()).max() / np.abs(tp[k].grad.numpy()).max()) for k in PARAM_KEYS)
    print(f"scene: {a.gaussians} Gaussians, {a.size}x{a.size} px, {a.threads} threads; load {os.getloadavg()[0]:.2f}")
    print(f"forward+backward  C++ {t_cpp * 1e3:8.1f} ms   torch twin {t_torch * 1e3:8.1f} ms   speed-up {t_torch / t_cpp:6.1f}x")
    print(f"agreement: forward max |diff| {fwd:.2e}, gradients max relative {grad:.2e}")


if __name__ == "__main__":
    main()
