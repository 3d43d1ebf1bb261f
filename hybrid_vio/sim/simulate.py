"""Writer glue: a scene config + seed -> an ASL sequence with ground truth.

Layout written (through hybrid_vio.io.asl.AslWriter, atomically):
  mav0/imu0, mav0/camK (data/, depth/, sensor.yaml, annotations.json), mav0/pressure0,
  mav0/state_groundtruth_estimate0 (body = IMU poses, velocity, true biases), animals.json,
  sim.json (scene, seed, duration and what was generated).
Deterministic per seed: every random draw comes from generators seeded by (seed, purpose).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from hybrid_vio.data.messages import ImuSample, MonoFrame, StereoFrame
from hybrid_vio.errors import InputError
from hybrid_vio.io.asl import AslWriter
from hybrid_vio.sim.animals import Animal, place_animals, write_animals_json
from hybrid_vio.sim.annotations import CocoWriter
from hybrid_vio.sim.appearance import pick_instances
from hybrid_vio.sim.config import SceneConfig
from hybrid_vio.sim.imu import ImuSeries, sample_offsets_ns, synthesize_imu
from hybrid_vio.sim.kinematics import build_rig, rig_kinematics, sensor_poses
from hybrid_vio.sim.parallel import render_frames
from hybrid_vio.sim.pressure import synthesize_pressure
from hybrid_vio.sim.renderer import Renderer
from hybrid_vio.sim.seabed import Seabed, make_seabed
from hybrid_vio.sim.sensor import expose, motion_blur
from hybrid_vio.sim.snow import MarineSnow
from hybrid_vio.sim.trajectory import SmoothTrajectory, make_survey
from hybrid_vio.trajectory import Trajectory

torch.set_num_threads(1)  # elementwise ops on a shared 2-core machine: 1 thread is 5x faster; determinism


@dataclass
class World:
    """Everything static of a simulated dive, built once from (scene, seed)."""

    scene: SceneConfig
    seed: int
    rig: object
    kin: object
    seabed: Seabed
    animals: list[Animal]
    traj: SmoothTrajectory
    renderer: Renderer | None
    snow: MarineSnow


def scaled_scene(scene: SceneConfig, scale: float) -> SceneConfig:
    """The scene at a lower image resolution (tests): intrinsics scale with the image."""
    if scale == 1.0:
        return scene
    if not 0.1 <= scale <= 1.0:
        raise InputError(f"render scale {scale} must be within 0.1..1")
    cams = tuple(
        replace(
            c,
            width=int(round(c.width * scale)),
            height=int(round(c.height * scale)),
            fx=c.fx * scale,
            fy=c.fy * scale,
            cx=(c.cx + 0.5) * scale - 0.5,
            cy=(c.cy + 0.5) * scale - 0.5,
        )
        for c in scene.rig.cameras
    )
    return replace(scene, rig=replace(scene.rig, cameras=cams))


def resolve_duration(scene: SceneConfig, duration_s: float | None, short: bool) -> float:
    if duration_s is not None:
        if not (np.isfinite(duration_s) and duration_s > 0):
            raise InputError(f"--duration {duration_s} s must be a positive number of seconds")
        return float(duration_s)
    return scene.short_duration_s if short else scene.duration_s


def build_world(scene: SceneConfig, seed: int, duration_s: float, render: bool = True) -> World:
    if seed < 0:
        raise InputError(f"--seed {seed} must be >= 0")
    torch.manual_seed(seed)
    kin = rig_kinematics(scene.rig)
    rig = build_rig(scene.name, scene.rig, kin)
    seabed = make_seabed(scene.seabed, seed, texture=render)
    try:
        traj = make_survey(scene.trajectory, scene.seabed, duration_s, seed)
    except ValueError as exc:
        raise InputError(f"scene {scene.name}: trajectory: {exc}") from None
    ahead = traj.position(0.0)[:2] + traj.rotation(0.0).apply([1.6, 0.0, 0.0])[:2]
    animals = place_animals(
        scene.animals.counts,
        scene.seabed.size_m,
        lambda xy: seabed.height_at(torch.as_tensor(xy, dtype=torch.float32)).numpy(),
        seed,
        scene.animals.clustered,
        first_patch_xy=ahead,
    )
    T_c_lamps = []
    for link in kin.camera_links:
        T_c_b = np.linalg.inv(kin.T_b(link))
        T_c_lamps.append([T_c_b @ kin.T_b(l) for l in kin.light_links])
    renderer = (
        Renderer(
            scene, list(rig.cameras), T_c_lamps, seabed, animals, appearance_seed=seed, real_appearance=scene.animals.appearance == "uodd"
        )
        if render
        else None
    )
    snow = MarineSnow(scene.water.snow_per_m3, seed)
    return World(scene, seed, rig, kin, seabed, animals, traj, renderer, snow)


def camera_offsets_ns(world: World) -> np.ndarray:
    """Frame stamps (mid-exposure) from the start, leaving half an exposure at both ends."""
    rate = world.scene.rig.camera_rate_hz
    half = world.scene.render.exposure_s / 2
    offs = np.rint(np.arange(int(np.floor((world.traj.duration_s - 2 * half) * rate)) + 1) * (1e9 / rate) + half * 1e9).astype(np.int64)
    return offs[offs * 1e-9 <= world.traj.duration_s - half]


def blackout_window(world: World) -> tuple[float, float]:
    """[t0, t1) s of the scene's blackout, centred in the run (empty if none)."""
    b = world.scene.blackout_s
    mid = world.traj.duration_s / 2
    return (mid - b / 2, mid + b / 2) if b > 0 else (0.0, 0.0)


def in_blackout(world: World, t_s: float) -> bool:
    a, b = blackout_window(world)
    return a <= t_s < b


def render_frame(world: World, t_s: float, frame_index: int, cpu_s: dict[str, float] | None = None) -> tuple[list[np.ndarray], list]:
    """Images (uint8) and the RenderOut of every camera at time t_s (mid-exposure).
    ``cpu_s``: if given, the process CPU seconds of each stage are added to it (bench)."""
    scene = world.scene
    r = world.renderer
    clock = _StageClock(cpu_s)
    dark = in_blackout(world, t_s)
    r.ambient_on, r.lamps_on = (0.015, 0.0) if dark else (1.0, 1.0)
    T_w_b = world.traj.matrices(np.array([t_s]))
    T_w_cs = [sensor_poses(T_w_b, world.kin.T_b(l))[0] for l in world.kin.camera_links]
    clock.lap("poses")
    outs = r.render(T_w_cs)
    clock.lap("ray cast + shading + water")
    taps = scene.render.blur_taps
    images = []
    for k, (cs, out, T_w_c) in enumerate(zip(r.cams, outs, T_w_cs)):
        img = out.radiance
        if scene.water.snow_per_m3 > 0:
            img = world.snow.render(
                cs.cam, T_w_c, cs.lamps, scene.lights, scene.water, r.ambient_on, r.lamps_on, out.depth_m, out=img.copy()
            )
            clock.lap("marine snow")
        if taps > 1:
            half = scene.render.exposure_s / 2
            ts = np.clip(np.array([t_s - half, t_s + half]), 0.0, world.traj.duration_s)
            T_ends = sensor_poses(world.traj.matrices(ts), world.kin.T_b(world.kin.camera_links[k]))
            img = motion_blur(img, out.depth_m, cs.cam, cs.rays_c, T_w_c, T_ends[0], T_ends[1], taps)
            clock.lap("motion blur")
        gen = torch.Generator().manual_seed(int(world.seed) * 1_000_003 + frame_index * 17 + k)
        images.append(expose(img, cs.vignette, scene.render, gen, scene.rig.colour))
        clock.lap("noise draws + exposure + 8 bit")
    return images, outs


class _StageClock:
    """Adds the process CPU time since the last lap to ``acc[name]`` (no-op without acc)."""

    def __init__(self, acc: dict[str, float] | None) -> None:
        self.acc = acc
        self.t = time.process_time() if acc is not None else 0.0

    def lap(self, name: str) -> None:
        if self.acc is not None:
            now = time.process_time()
            self.acc[name] = self.acc.get(name, 0.0) + now - self.t
            self.t = now


def simulate(
    scene: SceneConfig,
    seed: int,
    out_dir: str | Path,
    duration_s: float | None = None,
    short: bool = False,
    write_depth: bool = True,
    imu_noise: bool = True,
    overwrite: bool = False,
    render_scale: float = 1.0,
    frames: bool = True,
    progress=None,
    workers: int = 0,
) -> dict:
    """Writes the sequence; returns a summary (counts, timings). ``frames=False`` writes the
    inertial part only (IMU, pressure, ground truth, animals): for IMU checks in seconds.
    ``workers`` > 1 renders frames in that many processes (same bytes as one); 0 chooses."""
    t_start = time.perf_counter()
    duration = resolve_duration(scene, duration_s, short)
    scene = scaled_scene(scene, render_scale)
    if not 0 <= workers <= 64:
        raise InputError(f"--workers {workers} must be within 0..64 (0: automatic)")
    if workers == 0:  # automatic: a process per core once the frames outweigh the workers' start-up
        n_est = duration * scene.rig.camera_rate_hz if frames else 0
        workers = min(os.cpu_count() or 1, 8) if n_est >= 120 else 1
    # with workers the renderer (textures, backscatter tables) is built in them, not here
    world = build_world(scene, seed, duration, render=frames and workers == 1)
    rig = world.rig
    t0 = int(scene.t0_ns)
    rng_imu = np.random.default_rng([seed, 1])
    imu = synthesize_imu(world.traj, scene.rig.imu, rng_imu, noise=imu_noise)
    imu_ns = t0 + sample_offsets_ns(world.traj.duration_s, scene.rig.imu.rate_hz)[:-1]
    cam_ns = camera_offsets_ns(world) if frames else np.zeros(0, dtype=np.int64)
    out_dir = Path(out_dir)
    with AslWriter(out_dir, rig, overwrite=overwrite) as w:
        for k in range(len(imu.t_s)):
            w.write_imu(ImuSample(int(imu_ns[k]), imu.gyro_b_radps[k], imu.accel_b_mps2[k]))
        _write_groundtruth(w, world, imu, imu_ns)
        if rig.pressure is not None:
            for s in synthesize_pressure(world.traj, scene.rig.pressure, scene.water.surface_z_m, t0, np.random.default_rng([seed, 2])):
                w.write_pressure(s)
        cocos = [CocoWriter(cam) for cam in rig.cameras]
        t1 = time.perf_counter()
        for fr in render_frames(world, cam_ns * 1e-9, workers):
            i = fr.index
            t_ns = t0 + int(cam_ns[i])
            images = fr.images
            if rig.is_stereo:
                w.write_frame(StereoFrame(t_ns, images[0], images[1]))
            else:
                w.write_frame(MonoFrame(t_ns, 0, images[0]))
            for k, cam in enumerate(rig.cameras):
                if write_depth:
                    w.write_depth(k, t_ns, fr.depth_m[k])
                cocos[k].add_frame(t_ns - cam.time_offset_ns, fr.instance[k], world.animals)
            if progress is not None:
                progress(i + 1, len(cam_ns))
        t_render = time.perf_counter() - t1  # rendering and writing the frames
        for k, coco in enumerate(cocos):
            coco.write(w.mav0 / f"cam{k}" / "annotations.json")
        worn = pick_instances(world.animals, seed) if frames else None
        write_animals_json(w.tmp / "animals.json", world.animals, scene.name, seed, worn)
        summary = {
            "scene": scene.name,
            "seed": seed,
            "duration_s": world.traj.duration_s,
            "frames": len(cam_ns),
            "cameras": len(rig.cameras),
            "imu_samples": len(imu.t_s),
            "animals": len(world.animals),
            "imu_noise": imu_noise,
            "depth_maps": write_depth,
            "path_length_m": float(np.linalg.norm(np.diff(world.traj.position(imu.t_s), axis=0), axis=1).sum()),
            "blackout_window_s": list(blackout_window(world)),
        }
        tmp = w.tmp / "sim.json.tmp"
        tmp.write_text(json.dumps(summary, indent=1))  # no timings here: same seed, same bytes
        os.replace(tmp, w.tmp / "sim.json")
    summary["render_s"] = round(t_render, 3)
    summary["total_s"] = round(time.perf_counter() - t_start, 3)
    return summary


def _write_groundtruth(w: AslWriter, world: World, imu: ImuSeries, imu_ns: np.ndarray) -> None:
    t = imu.t_s
    q = world.traj.rotation(t).as_quat()
    traj = Trajectory(imu_ns, world.traj.position(t), q, frame="b", source=f"sim:{world.scene.name}", v_w=world.traj.velocity(t))
    w.write_groundtruth(traj, imu.b_g, imu.b_a)


__all__ = ["simulate", "build_world", "render_frame", "World"]
