"""The views of one specimen: undistorted crops of the keyframes that see it, linearised,
radiance-corrected (M8), with their camera, line-of-sight distances and (in simulation) the
true radiance the simulator renders in clear water.

Poses: the simulated sequence's ground truth (the world the simulator rebuilds from sim.json's
scene and seed) or an estimated run's trajectory (hybrid_vio.reconstruct.poses).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.medium.lamps import LampRig, lamp_backscatter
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
    truth: np.ndarray | None  # [h, w, 3] true radiance J of the simulator (simulation only)
    points_w: np.ndarray  # [h*w, 3] back-projected pixels (NaN where no depth)
    normals_w: np.ndarray  # [h*w, 3] unit surface normals from the depth (facing the camera)
    T_w_c: np.ndarray  # [4, 4] the camera's pose (world from camera)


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


def depth_normals(points_w: np.ndarray, shape: tuple[int, int], o_w: np.ndarray) -> np.ndarray:
    """[h*w, 3] unit normals of the back-projected depth grid (central differences), turned to
    face the camera centre ``o_w``; NaN where a neighbour has no depth."""
    P = points_w.reshape(*shape, 3)
    du = np.gradient(P, axis=1)
    dv = np.gradient(P, axis=0)
    n = np.cross(du, dv).reshape(-1, 3)
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    flip = ((o_w - points_w) * n).sum(1) < 0
    n[flip] *= -1
    return n


def correct(lin: np.ndarray, dist: np.ndarray, rays: np.ndarray, medium: list[ChannelFit] | None, lamps: LampRig | None) -> np.ndarray:
    """M8, after the lamps' backscatter is taken off where the medium gives a scatter albedo
    (``lamp_scatter``) and the lamps are known."""
    if medium is None:
        return lin
    if lamps is not None and "lamp_scatter" in medium[0].params:
        beta = [f.beta_per_m for f in medium]
        lin = lin - np.nan_to_num(lamp_backscatter(lamps, rays, dist, beta, medium[0].params["lamp_scatter"]))
    return restore(lin, dist, medium)


def make_view(
    name, cam, T_w_c, rect, lin_full, z_full, truth_full, maps, medium: list[ChannelFit] | None, lamps: LampRig | None = None
) -> CropView:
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
    corrected = correct(lin, dist, rays, medium, lamps)
    corrected = np.where(np.isfinite(corrected), corrected, lin)
    normals_w = depth_normals(points_w, (h, w), T_w_c[:3, 3])
    return CropView(name, pin, lin, dist, np.clip(corrected, 0, None), truth, points_w, normals_w, T_w_c)
