"""The shipped detector on simulator renders: COCO mAP@0.5 per scene and seed (issue 21 item 6).

    .venv/bin/python bench/bench_detector_renders.py [--scenes tank_survey harbor_turbid]
        [--seeds 1 2 3] [--frames 40] [--every-s 0.5] [--procedural] [--out runs/bench/detector_renders]
        [--models A.onnx B.onnx] [--reuse] [--json F]

For each scene and seed: renders cam0 frames every ``--every-s`` seconds of the survey (from
1 s on) with the simulator (``render_frame``, the frames ``hvio simulate`` writes), writes
them as PNGs with their COCO boxes (the simulator's annotations) under
``OUT/<scene>_s<seed>/``, then measures the detector with the handler of ``hvio eval
detector`` (C++ runtime) on that folder. Prints one row per model, scene and seed: boxes per
species and mAP@0.5 (all species present, per species), then each model's mean over the sets.
``--reuse`` measures the frames a previous call rendered into OUT (the same options). ``--figure``: the real boxes the
animals wear beside their renders. ``--procedural``: the animals keep the procedural texture
(the simulator before the UODD appearance), for comparison. Starfish are not a detector
class: their boxes are left out of the annotations given to the detector.
The same command line is in docs/simulator.md with its figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from detection_training.renders import SPECIES, TRAIN_MIN_SEED, render_set  # noqa: E402


def comparison_figure(world, frames_dir: Path, ann_path: Path, out_png: Path, per_species: int = 3) -> None:
    """Rows of (the real UODD box an animal wears | that animal in a render), the largest
    rendered boxes of each species, each animal once."""
    from hybrid_vio.sim.appearance import uodd_root

    doc = json.loads(ann_path.read_text())
    files = {im["id"]: im["file_name"] for im in doc["images"]}
    tiles, root = [], uodd_root()
    for k in range(len(SPECIES)):
        seen: set[int] = set()
        for a in sorted((a for a in doc["annotations"] if a["category_id"] == k), key=lambda a: -a["area"]):
            inst = world.renderer.appearance_instances[a["instance_id"]]
            if a["instance_id"] in seen or inst is None or len(seen) >= per_species:
                continue
            seen.add(a["instance_id"])
            pair = []
            for img, (x, y, w, h) in (
                (cv2.imread(str(root / "train" / inst.file_name)), inst.bbox_xywh),
                (cv2.imread(str(frames_dir / files[a["image_id"]])), a["bbox"]),
            ):
                m = 0.25 * max(w, h)
                x0, y0 = int(max(0, x - m)), int(max(0, y - m))
                pair.append(cv2.resize(img[y0 : int(y + h + m), x0 : int(x + w + m)], (160, 160), interpolation=cv2.INTER_AREA))
            tile = np.concatenate(pair, 1)
            cv2.putText(tile, f"{SPECIES[k]} UODD {inst.ann_id} | render", (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1)
            tiles.append(tile)
    if not tiles:
        return
    while len(tiles) % 3:
        tiles.append(np.zeros_like(tiles[0]))
    out_png.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out_png), np.concatenate([np.concatenate(tiles[i : i + 3], 1) for i in range(0, len(tiles), 3)]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["tank_survey", "harbor_turbid"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--every-s", type=float, default=0.5)
    ap.add_argument("--procedural", action="store_true", help="animals in the procedural texture (before)")
    ap.add_argument("--models", nargs="+", type=Path, help="detectors to measure (default: the shipped one)")
    ap.add_argument("--reuse", action="store_true", help="measure frames rendered before in OUT (same options)")
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "bench" / "detector_renders")
    ap.add_argument("--json", type=Path, help="also write the table here")
    ap.add_argument("--figure", type=Path, help="the real boxes beside the renders (first scene and seed) as a PNG")
    args = ap.parse_args()
    if any(s >= TRAIN_MIN_SEED for s in args.seeds):
        print(f"warning: seeds >= {TRAIN_MIN_SEED} are the training renders' seeds", file=sys.stderr)

    from hybrid_vio.eval.detector_eval import DEFAULT_MODEL

    models = args.models or [DEFAULT_MODEL]
    rows = []
    print(f"{'model':<22} {'scene':<14} {'seed':>4} {'boxes c/u/s':>12} {'mAP@0.5':>8} " + " ".join(f"{s:>12}" for s in SPECIES))
    for scene in args.scenes:
        for seed in args.seeds:
            d = args.out / f"{scene}_s{seed}{'_procedural' if args.procedural else ''}"
            ann = d / "annotations.json"
            if not (args.reuse and ann.is_file()):
                ann, world = render_set(scene, seed, args.frames, args.every_s, d, args.procedural)
                if args.figure and not rows:
                    comparison_figure(world, d, ann, args.figure)
            rows += [measure(m, scene, seed, d, ann) for m in models]
    for m in models:  # the mean over scenes and seeds, each set weighing the same
        mine = [r for r in rows if r["model"] == str(m)]
        per = {s: float(np.mean([r["per_class_map50"][s] for r in mine if r["boxes"][s]] or [np.nan])) for s in SPECIES}
        print(
            f"{m.name:<22} {'mean':<14} {len(mine):>4} {'':>12} {np.mean([r['map50'] for r in mine]):8.3f} "
            + " ".join(f"{v:12.3f}" for v in per.values())
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


def measure(model: Path, scene: str, seed: int, frames: Path, ann: Path) -> dict:
    """One row: the detector through the C++ runtime (handler of hvio eval detector) on a set."""
    from hybrid_vio.eval.detector_eval import evaluate_detector

    t0 = time.perf_counter()
    n = [sum(a["category_id"] == k for a in json.loads(ann.read_text())["annotations"]) for k in range(3)]
    rep = evaluate_detector(model, frames, ann)
    per = {s: rep["per_class"].get(s, {}).get("map50") for s in SPECIES}
    cells = " ".join(f"{v:12.3f}" if v is not None and n[k] else f"{'-':>12}" for k, v in enumerate(per.values()))
    print(f"{Path(model).name:<22} {scene:<14} {seed:>4} {'/'.join(map(str, n)):>12} {rep['map50']:8.3f} {cells}", flush=True)
    return {
        "model": str(model),
        "scene": scene,
        "seed": seed,
        "boxes": dict(zip(SPECIES, n)),
        "map50": rep["map50"],
        "per_class_map50": per,
        "seconds": round(time.perf_counter() - t0, 1),
    }


if __name__ == "__main__":
    sys.exit(main())
