"""(pixel, distance) samples for the medium fit: linear pixel values and line-of-sight
distances, from a simulated/recorded ASL sequence with depth maps or from real frames with a
metric depth map.

Linearisation: 8-bit values are decoded with the sensor's gamma, then divided by its gain and
vignetting (the photometric calibration; for the simulator's sequences it is the scene's
``render`` block named in sim.json, for real frames gamma 2.2 and no vignetting are assumed).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError


@dataclass
class Frames:
    """Linear images [N, H, W, C] (C = 3 RGB or 1 grey), distances [N, H, W] (NaN = none)."""

    lin: np.ndarray
    dist_m: np.ndarray
    names: list[str]
    source: str
    colour: bool
    info: dict = field(default_factory=dict)


def _read_png(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint8:
        raise InputError(f"{path}: not an 8-bit image")
    return img[..., ::-1] if img.ndim == 3 else img[..., None]  # BGR -> RGB


def real_frames(images: list[Path], depths: list[Path], gamma: float = 2.2, depth_scale: float = 1.0) -> Frames:
    """Real frames with metric depth maps (float TIFF in metres, or 16-bit PNG with
    ``depth_scale`` metres per unit; 0 / NaN = none). The maps are taken as ranges along the
    line of sight (Sea-thru's convention: the pile's README does not say)."""
    if len(images) != len(depths) or not images:
        raise InputError(f"medium fit: {len(images)} --image and {len(depths)} --depth given, need equal, >= 1")
    lins, dists = [], []
    for ip, dp in zip(images, depths):
        img = _read_png(Path(ip))
        dep = cv2.imread(str(dp), cv2.IMREAD_UNCHANGED)
        if dep is None or dep.ndim != 2:
            raise InputError(f"{dp}: not a single-channel depth map")
        if dep.shape != img.shape[:2]:
            raise InputError(f"{dp}: depth is {dep.shape[1]}x{dep.shape[0]}, image {ip} is {img.shape[1]}x{img.shape[0]}")
        d = dep.astype(np.float64) * depth_scale
        d[~np.isfinite(d) | (d <= 0)] = np.nan
        lins.append((img.astype(np.float64) / 255.0) ** gamma)
        dists.append(d)
    return Frames(np.stack(lins), np.stack(dists), [Path(p).stem for p in images], "real", lins[0].shape[-1] == 3, {"gamma": gamma})


def sequence_frames(seq_dir: Path, n_frames: int = 8, cam_id: int = 0) -> Frames:
    """``n_frames`` evenly spaced frames of camera ``cam_id`` of a simulated ASL sequence with
    depth maps (z along the optical axis, turned into ranges with the camera's rays)."""
    from hybrid_vio.io.asl import AslSequence
    from hybrid_vio.sim.camera import pixel_rays
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.sensor import vignette

    seq = AslSequence(seq_dir)
    sim_json = seq.root / "sim.json"
    if not sim_json.exists():
        raise InputError(
            f"{sim_json}: missing; the photometric calibration of a sequence is read from the simulator's sim.json (scene name)"
        )
    scene = load_scene(json.loads(sim_json.read_text())["scene"])
    cam = seq.rig.cameras[cam_id]
    rows = seq.camera_index(cam_id)
    if not rows:
        raise InputError(f"{seq_dir}: camera {cam_id} has no frames")
    picks = np.unique(np.linspace(0, len(rows) - 1, min(n_frames, len(rows))).round().astype(int))
    rays = pixel_rays(cam)
    ray_len = np.linalg.norm(rays, axis=-1)
    vig = vignette(cam, ray_len.reshape(-1), scene.render.vignetting)
    lins, dists, names = [], [], []
    for i in picks:
        t, path = rows[i]
        z = seq.depth(cam_id, t)
        if z is None:
            raise InputError(f"{seq_dir}: frame {t} of cam{cam_id} has no depth map (simulate with depth)")
        raw = _read_png(path).astype(np.float64) / 255.0
        lins.append(raw**scene.render.gamma / (scene.render.gain * vig[..., None]))
        dists.append(z * ray_len)
        names.append(str(t))
    info = {
        "scene": scene.name,
        "gain": scene.render.gain,
        "gamma": scene.render.gamma,
        "vignetting": scene.render.vignetting,
        "cam": cam_id,
    }
    return Frames(np.stack(lins), np.stack(dists), names, str(seq_dir), scene.rig.colour, info)


def truth_of(frames: Frames) -> dict | None:
    """The simulated water (evaluation only): beta_c, B_c per channel, or their luminance
    mix for a grey sensor (0.30 R + 0.59 G + 0.11 B, the simulator's mono weights)."""
    if "scene" not in frames.info:
        return None
    from hybrid_vio.sim.config import load_scene

    w = load_scene(frames.info["scene"]).water
    beta, veil = list(w.beta_per_m), list(w.veil_rgb)
    if frames.colour:
        return {"beta_per_m": beta, "B": veil}
    mix = np.array([0.30, 0.59, 0.11])
    return {"beta_per_m": [float(mix @ beta)], "B": [float(mix @ veil)], "note": "grey sensor: luminance mix"}
