"""Simulator renders as COCO detection sets: the frames and boxes the detector is measured on
(bench/bench_detector_renders.py) and trained on (``render-set`` below, seeds >= 100 only).

A set is a folder of cam0 PNGs (optionally cam1 too) and ``annotations.json`` (the simulator's
boxes from the instance map; starfish left out: not a detector class).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import cv2

SPECIES = ("sea_cucumber", "sea_urchin", "scallop")
TRAIN_MIN_SEED = 100  # evaluation uses seeds below this (1-6, 51-53): training never sees them


def render_set(
    scene_name: str,
    seed: int,
    frames: int,
    every_s: float,
    out: Path,
    procedural: bool,
    start_s: float = 1.0,
    cameras: int = 1,
    scale: float = 1.0,
):
    """PNG frames of the first ``cameras`` cameras every ``every_s`` from ``start_s`` and their
    COCO annotations (detector species only); returns the json's path and the world.
    ``scale`` < 1 renders smaller images (as ``hvio simulate --scale``): 0.5 gives 320 x 240,
    about what the 320 x 256 detector input keeps of a 640 x 480 frame, at a quarter of the cost."""
    from hybrid_vio.sim.annotations import CocoWriter
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import build_world, render_frame, scaled_scene

    scene = load_scene(scene_name)
    look = "procedural" if procedural else "uodd"
    scene = dataclasses.replace(scene, animals=dataclasses.replace(scene.animals, appearance=look))
    scene = scaled_scene(scene, scale)
    duration = start_s + frames * every_s + 1.0
    world = build_world(scene, seed, duration)
    cams = world.rig.cameras[:cameras]
    coco = CocoWriter(cams[0])
    out.mkdir(parents=True, exist_ok=True)
    for i in range(frames):
        t_s = start_s + i * every_s
        images, outs = render_frame(world, t_s, i)
        stamp = int(round(t_s * 1e9))
        for k in range(len(cams)):
            name = f"{stamp}.png" if k == 0 else f"{stamp}_cam{k}.png"
            cv2.imwrite(str(out / name), images[k])
            coco.add_frame(stamp, outs[k].instance, world.animals)
            coco.images[-1]["file_name"] = name
    coco.annotations = [a for a in coco.annotations if a["category_id"] < len(SPECIES)]
    path = out / "annotations.json"
    coco.write(path)
    return path, world


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="training renders: python -m detection_training.renders")
    ap.add_argument("--scenes", nargs="+", default=["tank_survey", "tank_revisit", "tank_circuit"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[100, 101])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--every-s", type=float, default=1.0)
    ap.add_argument("--start-s", type=float, default=1.0)
    ap.add_argument("--cameras", type=int, default=2)
    ap.add_argument("--scale", type=float, default=0.5, help="image resolution scale (as hvio simulate --scale)")
    ap.add_argument("--uodd-look", action="store_true", help="animals wear UODD instances (default: procedural)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    bad = [s for s in args.seeds if s < TRAIN_MIN_SEED]
    if bad:
        ap.error(f"--seeds {bad}: training renders use seeds >= {TRAIN_MIN_SEED} (lower seeds are evaluation seeds)")
    for scene in args.scenes:
        for seed in args.seeds:
            t0 = time.perf_counter()
            d = args.out / f"{scene}_s{seed}"
            if (d / "annotations.json").exists():
                print(f"{d}: done before, kept", flush=True)
                continue
            ann, _ = render_set(scene, seed, args.frames, args.every_s, d, not args.uodd_look, args.start_s, args.cameras, args.scale)
            n = [sum(a["category_id"] == k for a in json.loads(ann.read_text())["annotations"]) for k in range(3)]
            print(f"{d}: boxes c/u/s {n} in {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
