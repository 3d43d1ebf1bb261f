"""Keeps the simulator honest (method.md section 5): colour statistics of rendered frames
against the real frames in ../shared/data (uodd/, seathru_pile/), a fit of beta_c and B_c on
the real harbour frames with metric depth, and the sample frames of docs/sim/.

    .venv/bin/python bench/sim_colour_stats.py [--data ../shared/data] [--write-docs]

Prints, per scene and per real set: per-channel mean and spread (std) of 8-bit RGB, and RMS
contrast (std / mean of luminance) in distance bins.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
BINS_M = (0.5, 1.0, 1.4, 1.8, 2.3, 3.0, 4.5)
DOC_TIMES_S = {"tank_survey": 2.5, "harbor_turbid": 40.0, "pool_repetitive": 30.0, "agile_blur": None, "blackout": None}


def channel_stats(images_rgb: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    means = np.array([im.reshape(-1, 3).mean(0) for im in images_rgb])
    stds = np.array([im.reshape(-1, 3).std(0) for im in images_rgb])
    return means, stds


def fmt(v) -> str:
    return "(" + ", ".join(f"{x:5.1f}" for x in v) + ")"


def contrast_vs_distance(grey: np.ndarray, dist: np.ndarray) -> list[str]:
    out = []
    for a, b in zip(BINS_M[:-1], BINS_M[1:]):
        m = (dist >= a) & (dist < b)
        if m.sum() < 500:
            out.append("   -  ")
            continue
        v = grey[m].astype(np.float64)
        out.append(f"{v.std() / max(v.mean(), 1e-6):6.3f}")
    return out


def fit_water(rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """M7 on a real frame: B_c from the open water (pixels without depth: the pile's depth map
    covers only the pile, 0.65-1.23 m away), then beta_c from the darkest pile pixels, which
    are nearly pure backscatter: dark_c = B_c (1 - exp(-beta_c d)) at their median distance d."""
    x = (rgb.astype(np.float64) / 255.0) ** 2.2  # to linear radiance, as the simulator's gamma
    ok = np.isfinite(depth) & (depth > 0.1)
    B = np.percentile(x[~ok], 75, axis=0)
    d = float(np.median(depth[ok]))
    dark = np.percentile(x[ok], 1.0, axis=0)
    beta = -np.log(np.clip(1 - dark / np.maximum(B, 1e-6), 1e-6, 1.0)) / d
    return beta, B, d


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.environ.get("HVIO_SHARED_DATA", str(ROOT.parent / "shared" / "data")))
    ap.add_argument("--frames", type=int, default=6, help="rendered frames per scene for the statistics")
    ap.add_argument("--write-docs", action="store_true", help="write docs/sim/<scene>.png sample frames")
    ap.add_argument("--real-only", action="store_true", help="only the real frames' statistics and fits")
    args = ap.parse_args()
    data = Path(args.data)

    import torch

    from hybrid_vio.sim.config import load_scene, scene_names
    from hybrid_vio.sim.simulate import build_world, camera_offsets_ns, render_frame, scaled_scene

    torch.set_num_threads(1)
    print("== real frames ==")
    uodd = sorted(glob.glob(str(data / "uodd" / "val" / "*.jpg")))
    if uodd:
        ims = [cv2.cvtColor(cv2.resize(cv2.imread(f), (400, 300)), cv2.COLOR_BGR2RGB) for f in uodd]
        m, s = channel_stats(ims)
        print(
            f"uodd/val ({len(ims)} images) RGB mean {fmt(m.mean(0))} [p5 {fmt(np.percentile(m, 5, 0))} .. "
            f"p95 {fmt(np.percentile(m, 95, 0))}]  std {fmt(s.mean(0))}"
        )
    pile = sorted(glob.glob(str(data / "seathru_pile" / "images" / "*.png")))
    if pile:
        for f in pile:
            rgb = cv2.cvtColor(cv2.imread(f), cv2.COLOR_BGR2RGB)
            stamp = Path(f).stem.split("_")[-1]
            depth = cv2.imread(str(data / "seathru_pile" / "depths" / f"depth_{stamp}.tif"), cv2.IMREAD_UNCHANGED)
            depth = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype(np.float64)
            m, s = channel_stats([rgb])
            beta, B, d = fit_water(rgb, depth)
            grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
            lum = 0.299 * m[0, 0] + 0.587 * m[0, 1] + 0.114 * m[0, 2]
            print(
                f"seathru_pile {stamp}: RGB mean {fmt(m[0])} std {fmt(s[0])} grey mean {lum:5.1f} "
                f"std {grey.std():5.1f}; M7 fit (linear): B_c {np.round(B, 3)}, beta_c {np.round(beta, 2)} /m (pile at {d:.2f} m)"
            )
            print(f"   contrast (std/mean of grey) per distance bin {BINS_M}: {' '.join(contrast_vs_distance(grey, depth))}")
    if args.real_only:
        return 0
    print("== rendered frames (left camera) ==")
    docs = ROOT / "docs" / "sim"
    for name in scene_names():
        scene = load_scene(name)
        world = build_world(scaled_scene(scene, 0.5), 0, 80.0)
        offs = camera_offsets_ns(world)
        picks = np.linspace(0, len(offs) - 1, args.frames + 2)[1:-1].astype(int)
        ims, conts = [], []
        for i in picks:
            images, outs = render_frame(world, offs[i] * 1e-9, int(i))
            im = images[0] if images[0].ndim == 3 else cv2.cvtColor(images[0], cv2.COLOR_GRAY2BGR)
            rgb = cv2.cvtColor(im, cv2.COLOR_BGR2RGB)
            ims.append(rgb)
            dist = outs[0].depth_m * world.renderer.cams[0].ray_len.reshape(outs[0].depth_m.shape)
            conts.append(contrast_vs_distance(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), dist))
        m, s = channel_stats(ims)
        grey = np.mean([cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).std() for im in ims])
        print(f"{name}: RGB mean {fmt(m.mean(0))} [min {fmt(m.min(0))} .. max {fmt(m.max(0))}]  std {fmt(s.mean(0))} grey std {grey:5.1f}")
        print(f"   contrast per distance bin {BINS_M}: {' '.join(conts[len(conts) // 2])}")
        if args.write_docs:
            docs.mkdir(parents=True, exist_ok=True)
            write_doc_frame(name, docs)
    return 0


def save_small_png(bgr: np.ndarray, path: Path) -> None:
    """A 256-colour palette PNG (a few tens of KB): small enough for the repository."""
    from PIL import Image

    Image.fromarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)).quantize(256, dither=Image.Dither.NONE).save(path, optimize=True)


def write_doc_frame(name: str, docs: Path) -> None:
    """A full-resolution frame of the scene, at a moment with animals in view, 320 px wide."""
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import blackout_window, build_world, camera_offsets_ns, render_frame

    scene = load_scene(name)
    world = build_world(scene, 0, 80.0)
    offs = camera_offsets_ns(world)
    if name == "blackout":
        a, b = blackout_window(world)
        times = [a - 0.3, (a + b) / 2]
    elif DOC_TIMES_S.get(name):
        times = [DOC_TIMES_S[name]]
    else:  # the moment with the most animal pixels among a few candidates
        cands = offs[:: max(1, len(offs) // 24)] * 1e-9
        scores = []
        for t in cands:
            _, outs = render_frame(world, float(t), 0)
            scores.append(int((outs[0].instance >= 0).sum()))
        times = [float(cands[int(np.argmax(scores))])]
    tiles = []
    for k, t in enumerate(times):
        images, _ = render_frame(world, t, k)
        for im in images[: (2 if (len(images) > 1 and len(times) == 1) else 1)]:
            im = im if im.ndim == 3 else cv2.cvtColor(im, cv2.COLOR_GRAY2BGR)
            tiles.append(cv2.resize(im, (320, int(round(320 * im.shape[0] / im.shape[1]))), interpolation=cv2.INTER_AREA))
    save_small_png(np.hstack(tiles), docs / f"{name}.png")
    print(f"   wrote {docs / (name + '.png')} (t = {', '.join(f'{t:.1f}' for t in times)} s)")


if __name__ == "__main__":
    raise SystemExit(main())
