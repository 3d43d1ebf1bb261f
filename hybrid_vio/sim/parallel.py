"""Frames rendered in worker processes, delivered in order.

Each worker builds the same World from (scene, seed, duration) — every random draw of the
simulator is seeded by (seed, purpose, frame index), so a frame's bytes do not depend on which
process renders it — and renders whole frames on one thread (the C++ kernels of sim_cpp/ and
one torch thread for the seeded noise draws). Processes, not threads: frames are independent,
and one frame per core needs no locking or shared state.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch

from hybrid_vio.sim.config import SceneConfig


@dataclass
class RenderedFrame:
    index: int
    images: list[np.ndarray]  # uint8 per camera (BGR or grey)
    depth_m: list[np.ndarray]  # float32 [H, W] per camera, inf = nothing hit
    instance: list[np.ndarray]  # int32 [H, W] per camera, animal id or -1
    worker_pid: int = 0  # the process that rendered it (benchmarks tell warm workers by it)


_WORLD = None  # the worker's own World


def _init_worker(scene: SceneConfig, seed: int, duration_s: float) -> None:
    global _WORLD
    from hybrid_vio.sim.simulate import build_world

    torch.set_num_threads(1)
    _WORLD = build_world(scene, seed, duration_s)


def render_one(world, index: int, t_s: float) -> RenderedFrame:
    from hybrid_vio.sim.simulate import render_frame

    images, outs = render_frame(world, t_s, index)
    return RenderedFrame(index, images, [o.depth_m for o in outs], [o.instance for o in outs], os.getpid())


def _render_in_worker(index: int, t_s: float) -> RenderedFrame:
    return render_one(_WORLD, index, t_s)


def render_frames(world, t_s: np.ndarray, workers: int = 1) -> Iterator[RenderedFrame]:
    """Frames at mid-exposure times ``t_s`` (seconds from the start) in order; ``workers`` > 1
    renders them in that many processes (spawned: no fork of a process holding OpenMP threads),
    keeping at most two frames per worker in flight so memory stays flat."""
    if workers <= 1:
        for i, t in enumerate(t_s):
            yield render_one(world, i, float(t))
        return
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(world.scene, world.seed, world.traj.duration_s)
    ) as pool:
        pending: deque = deque()
        next_i = 0
        while next_i < len(t_s) or pending:
            while next_i < len(t_s) and len(pending) < 2 * workers:
                pending.append(pool.submit(_render_in_worker, next_i, float(t_s[next_i])))
                next_i += 1
            yield pending.popleft().result()
