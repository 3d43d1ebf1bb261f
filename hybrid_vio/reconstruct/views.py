"""The views of one specimen: undistorted crops of the keyframes that see it, linearised,
radiance-corrected (M8), with their camera, line-of-sight distances and (in simulation) the
true radiance the simulator renders in clear water.

Poses: the simulated sequence's ground truth (the world the simulator rebuilds from sim.json's
scene and seed); an estimated run's poses are not wired in yet (docs/reconstruction.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.medium.model import ChannelFit, restore
from hybrid_vio.splat.camera import PinholeCamera


@dataclass
class SpecimenBox:
    """World box around the animal: centre, rotation (box axes = columns), half-extents (m)."""

    centre_w: np.ndarray
    R_w_box: np.ndarray
    half_m: np.ndarray

    def corners(self) -> np.ndarray:
        s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
        return self.centre_w + (s * self.half_m) @ self.R_w_box.T

    def contains(self, p_w: np.ndarray, pad: float = 1.0) -> np.ndarray:
        local = (p_w - self.centre_w) @ self.R_w_box
        return np.all(np.abs(local) <= self.half_m * pad, axis=1)


@dataclass
class CropView:
    name: str
    cam: PinholeCamera  # the crop's pinhole camera
    observed_lin: np.ndarray  # [h, w, 3] linear, as the sensor saw it (after gain/vignette)
    dist_m: np.ndarray  # [h, w] line-of-sight distance, NaN = none
    corrected: np.ndarray  # [h, w, 3] M8-restored radiance (= observed without a medium)
    truth: np.ndarray | None  # [h, w, 3] clear-water radiance (simulation only)
    points_w: np.ndarray  # [h*w, 3] back-projected pixels (NaN where no depth)


def animal_box(seq_dir: Path, animal_id: int, margin: float = 1.6) -> tuple[SpecimenBox, dict]:
    """The simulator's annotation of the animal (until the census writes animals.csv)."""
    path = seq_dir / "animals.json"
    try:
        animals = json.loads(path.read_text())["animals"]
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"{path}: cannot read the animals' annotations ({exc})") from None
    match = [a for a in animals if a["id"] == animal_id]
    if not match:
        raise InputError(f"{path}: no animal with id {animal_id} (ids 0..{len(animals) - 1})")
    a = match[0]
    T = np.asarray(a["T_w_animal"], dtype=np.float64)
    half = np.asarray(a["extent_m"], dtype=np.float64) / 2 * margin
    return SpecimenBox(T[:3, 3].copy(), T[:3, :3].copy(), half), a


def clear_water_world(world):
    """A renderer of the same scene with no attenuation and no veil (true radiance), built
    beside the simulator's own (hybrid_vio.sim is not modified)."""
    from hybrid_vio.sim.renderer import Renderer

    water = replace(world.scene.water, beta_per_m=(0.0, 0.0, 0.0), veil_rgb=(0.0, 0.0, 0.0))
    scene = replace(world.scene, water=water)
    T_c_lamps = []
    for link in world.kin.camera_links:
        T_c_b = np.linalg.inv(world.kin.T_b(link))
        T_c_lamps.append([T_c_b @ world.kin.T_b(lamp) for lamp in world.kin.light_links])
    return Renderer(scene, list(world.rig.cameras), T_c_lamps, world.seabed, world.animals)


def crop_rect(box: SpecimenBox, cam, T_w_c: np.ndarray, pad_px: int = 8) -> tuple[int, int, int, int] | None:
    """Window (x0, y0, w, h) of the box's projection in the undistorted (pinhole, same K)
    image, or None if the box is not wholly in front of the camera and inside the image."""
    T_c_w = np.linalg.inv(T_w_c)
    pc = box.corners() @ T_c_w[:3, :3].T + T_c_w[:3, 3]
    if not (pc[:, 2] > 0.05).all():
        return None
    uv = np.stack([cam.fx * pc[:, 0] / pc[:, 2] + cam.cx, cam.fy * pc[:, 1] / pc[:, 2] + cam.cy], 1)
    x0, y0 = np.floor(uv.min(0)).astype(int) - pad_px
    x1, y1 = np.ceil(uv.max(0)).astype(int) + pad_px
    if x0 < 0 or y0 < 0 or x1 > cam.width or y1 > cam.height:
        return None
    return int(x0), int(y0), int(x1 - x0), int(y1 - y0)


def undistort_maps(cam) -> tuple[np.ndarray, np.ndarray]:
    """Maps from the pinhole image with the same K to the distorted one (for cv2.remap)."""
    from hybrid_vio.sim.camera import project

    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    rays = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], -1).reshape(-1, 3)
    uv, _ = project(cam, rays)
    return (uv[:, 0].reshape(u.shape).astype(np.float32), uv[:, 1].reshape(u.shape).astype(np.float32))


def make_view(name, cam, T_w_c, rect, lin_full, z_full, truth_full, maps, medium: list[ChannelFit] | None) -> CropView:
    """Undistorts (pinhole with the same K), crops to ``rect``, corrects and back-projects."""
    x0, y0, w, h = rect
    mx, my = maps[0][y0 : y0 + h, x0 : x0 + w], maps[1][y0 : y0 + h, x0 : x0 + w]
    lin = cv2.remap(lin_full.astype(np.float32), mx, my, cv2.INTER_LINEAR).astype(np.float64)
    z = cv2.remap(np.nan_to_num(z_full, nan=0.0).astype(np.float32), mx, my, cv2.INTER_NEAREST).astype(np.float64)
    z[z <= 0] = np.nan
    truth = None
    if truth_full is not None:
        truth = cv2.remap(truth_full.astype(np.float32), mx, my, cv2.INTER_LINEAR).astype(np.float64)
    pin = PinholeCamera.from_pose(T_w_c, cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy).crop(x0, y0, w, h)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    rays = np.stack([(u - pin.cx) / pin.fx, (v - pin.cy) / pin.fy, np.ones_like(u)], -1)
    dist = z * np.linalg.norm(rays, axis=-1)
    p_c = (rays * z[..., None]).reshape(-1, 3)
    points_w = p_c @ T_w_c[:3, :3].T + T_w_c[:3, 3]
    corrected = lin if medium is None else restore(lin, dist, medium)
    corrected = np.where(np.isfinite(corrected), corrected, lin)
    return CropView(name, pin, lin, dist, np.clip(corrected, 0, None), truth, points_w)
