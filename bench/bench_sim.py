"""Rendered frames per second of the simulator (target: >= 10 stereo 640x480 frames/s).

    .venv/bin/python bench/bench_sim.py [--scene tank_survey] [--frames 20] [--threads 1] [--workers 2]
        [--appearance-cost]

Times render_frame (ray casting, shading, water, lamps' backscatter, marine snow, motion blur,
sensor noise, 8-bit) for consecutive frames of a scene, without PNG writing, in this process;
with --workers N also the frames/s of N worker processes (what `hvio simulate` uses), timed
once every worker has delivered two frames (start-up and warm-up excluded, reported apart). Prints
the machine load beside the figures since this machine is shared.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="tank_survey")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=0, help="also time N rendering processes (0: skip)")
    ap.add_argument(
        "--appearance-cost", action="store_true", help="also: the renderer with the UODD animals vs the procedural ones, interleaved"
    )
    args = ap.parse_args()

    import torch

    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import build_world, camera_offsets_ns, render_frame

    scene = load_scene(args.scene)
    if args.appearance_cost:  # the world's renderer wears the UODD instances, compared below
        import dataclasses

        scene = dataclasses.replace(scene, animals=dataclasses.replace(scene.animals, appearance="uodd"))
    t0 = time.perf_counter()
    world = build_world(scene, args.seed, 60.0)
    torch.set_num_threads(args.threads)
    t_build = time.perf_counter() - t0
    offs = camera_offsets_ns(world)[: args.frames + 2]
    render_frame(world, offs[0] * 1e-9, 0)  # warm-up
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    for i, off in enumerate(offs[1 : args.frames + 1]):
        render_frame(world, off * 1e-9, i + 1)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    stages: dict[str, float] = {}
    for i, off in enumerate(offs[1 : args.frames + 1]):  # again, with per-stage CPU clocks
        render_frame(world, off * 1e-9, i + 1, cpu_s=stages)
    cams = world.rig.cameras
    n = len(offs[1 : args.frames + 1])
    kind = "stereo" if len(cams) > 1 else "mono"
    print(f"scene {scene.name}: {kind} {cams[0].width}x{cams[0].height}, {n} frames, torch threads {args.threads}")
    print(f"world build (textures, backscatter tables): {t_build:.2f} s")
    print(
        f"rendered {kind} frames/s: {n / wall:.2f}  (wall {wall / n * 1e3:.0f} ms/frame, "
        f"CPU {cpu / n * 1e3:.0f} ms/frame -> {n / max(cpu, 1e-9):.2f} frames per CPU-second)"
    )
    print(f"load average (1 min) at start/end: {load0:.2f} / {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    n_s = len(offs[1 : args.frames + 1])
    print("CPU ms per frame by stage (all cameras): " + ", ".join(f"{k} {v / n_s * 1e3:.1f}" for k, v in stages.items()))
    if args.appearance_cost:
        _appearance_cost(world, scene, offs[1 : args.frames + 1])
    if args.workers > 1:
        _time_workers(world, kind, args.workers, args.frames)
    return 0


def _time_workers(world, kind: str, workers: int, frames: int) -> None:
    """Frames per second of N rendering processes, after their start-up and warm-up."""
    from hybrid_vio.sim.parallel import render_frames
    from hybrid_vio.sim.simulate import camera_offsets_ns

    # the workers build their worlds concurrently (one may finish seconds after the other on a
    # loaded machine) and a fresh process's first frames touch its textures for the first
    # time: timing starts once every worker has delivered two frames
    t_s = camera_offsets_ns(world)[: 8 * workers + frames] * 1e-9
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    it = render_frames(world, t_s, workers)
    seen: dict[int, int] = {}
    warm = 0
    while len(seen) < workers or min(seen.values()) < 2:
        fr = next(it, None)
        if fr is None:
            break
        seen[fr.worker_pid] = seen.get(fr.worker_pid, 0) + 1
        warm += 1
    t_first = time.perf_counter() - t0
    t1 = time.perf_counter()
    n_got = 0
    for _ in range(frames):
        if next(it, None) is None:
            break
        n_got += 1
    wall_w = time.perf_counter() - t1
    it.close()  # shuts the pool down (the frames in flight finish first)
    print(
        f"{workers} worker processes: {n_got / wall_w:.2f} {kind} frames/s over {n_got} frames "
        f"(start-up and {warm} warm-up frames {t_first:.1f} s, not counted); "
        f"load {load0:.2f} / {os.getloadavg()[0]:.2f}"
    )


def _appearance_cost(world, scene, offs) -> None:
    """CPU of Renderer.render (ray cast + shading + water) with the animals wearing UODD
    instances and with the procedural animals, frame by frame in turns: a ratio that holds on a
    loaded machine."""
    import numpy as np

    from hybrid_vio.sim.kinematics import sensor_poses
    from hybrid_vio.sim.renderer import Renderer

    T_c_lamps = []
    for link in world.kin.camera_links:
        T_c_b = np.linalg.inv(world.kin.T_b(link))
        T_c_lamps.append([T_c_b @ world.kin.T_b(lk) for lk in world.kin.light_links])
    procedural = Renderer(scene, list(world.rig.cameras), T_c_lamps, world.seabed, world.animals, real_appearance=False)
    acc = {"UODD instances": 0.0, "procedural": 0.0}
    for off in offs:
        T = [sensor_poses(world.traj.matrices(np.array([off * 1e-9])), world.kin.T_b(lk))[0] for lk in world.kin.camera_links]
        for name, r in (("UODD instances", world.renderer), ("procedural", procedural)):
            t0 = time.process_time()
            r.render(T)
            acc[name] += time.process_time() - t0
    print("ray cast + shading + water, CPU ms per frame: " + ", ".join(f"{k} {v / max(len(offs), 1) * 1e3:.1f}" for k, v in acc.items()))


if __name__ == "__main__":
    raise SystemExit(main())
