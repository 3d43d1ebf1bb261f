"""The ray-casting renderer: per-pixel rays through the camera model into the scene — the
height-field floor (Newton steps on h with its exact gradient), tank walls and the water
surface as planes, animals as the height fields of real UODD instances (silhouette, relief and
albedo cut from the training images, hybrid_vio.sim.appearance) or, without the data and for
starfish, analytic ellipsoids with procedural texture — shaded with the
ambient light and the vehicle's lamps and seen through the water (method.md M7 with the lamps'
backscatter, see hybrid_vio.sim.water). The per-pixel work is the C++ kernel
``hybrid_vio.sim._native.Raycaster`` (sim_cpp/src/raycast.cpp); this module prepares its
static data once and, per frame, the camera pose and the animals in view.

Outputs per camera: linear radiance [3, H, W], depth along the optical axis [H, W] (inf where
nothing is hit), instance ids [H, W] (-1 = no animal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from hybrid_vio.data.rig import CameraModel
from hybrid_vio.sim.animals import CLASS_ID, CLASSES, Animal
from hybrid_vio.sim.appearance import animal_appearances
from hybrid_vio.sim.camera import pixel_rays, project
from hybrid_vio.sim.config import LightsConfig, SceneConfig, WaterConfig
from hybrid_vio.sim.kernels import native as _native
from hybrid_vio.sim.seabed import Seabed
from hybrid_vio.sim.sensor import vignette
from hybrid_vio.sim.water import D_MAX_M, D_MIN_M, Lamp, backscatter_table

NEWTON_STEPS = 4
T_MAX_M = _native.T_MAX_M
# texture noise of each class: plane waves per metre (a band around this spatial frequency)
TEXTURE_FREQ_PER_M = {"sea_cucumber": 55.0, "sea_urchin": 90.0, "scallop": 40.0, "starfish": 60.0}


@dataclass
class CameraState:
    cam: CameraModel
    rays_c: np.ndarray  # [HW, 3] float32, z = 1
    ray_len: np.ndarray  # [HW] float32
    lamps: list[Lamp]
    bs_table: np.ndarray  # [h, w, N_D, 3] float32, see water.backscatter_table
    vignette: np.ndarray  # [H, W] float32 lens fall-off (fixed per camera)
    index: int  # the kernel's camera slot


@dataclass
class RenderOut:
    radiance: np.ndarray  # [3, H, W] float32, linear, camera-sensor irradiance units
    depth_m: np.ndarray  # [H, W] float32, z in the optical frame, inf = none
    instance: np.ndarray  # [H, W] int32 animal id, -1 = none


def _texture_freqs(seed: int, k: int, f_per_m: float) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    dirs = torch.randn(k, 3, generator=g)
    dirs = dirs / dirs.norm(dim=1, keepdim=True)
    mags = f_per_m * (0.6 + 0.8 * torch.rand(k, generator=g))
    return dirs * mags[:, None] * 2 * math.pi, torch.rand(k, generator=g) * 2 * math.pi


def _hwc(m: torch.Tensor) -> np.ndarray:
    """[1, C, H, W] map -> contiguous float32 [H, W, C] (a texel's channels side by side)."""
    return np.ascontiguousarray(m[0].permute(1, 2, 0).numpy(), dtype=np.float32)


class Renderer:
    def __init__(
        self,
        scene: SceneConfig,
        cameras: list[CameraModel],
        T_c_lamps: list[list[np.ndarray]],
        seabed: Seabed,
        animals: list[Animal],
        appearance_seed: int = 0,
        real_appearance: bool = False,
    ) -> None:
        """``real_appearance``: the animals of UODD species wear real instances picked with
        ``appearance_seed`` (hybrid_vio.sim.appearance); False keeps the procedural texture."""
        self.scene = scene
        self.water: WaterConfig = scene.water
        self.lights: LightsConfig = scene.lights
        self.seabed = seabed
        self.animals = animals
        waves = [_texture_freqs(100 + i, 24, TEXTURE_FREQ_PER_M[c]) for i, c in enumerate(CLASSES)]
        # Newton steps on the height field: a gentle floor converges in 2 (checked: residual
        # below 1 mm), relief with mounds needs 4
        self.newton_steps = 2 if scene.seabed.relief_m <= 0.1 else NEWTON_STEPS
        self.kernel = _native.Raycaster(
            height=_hwc(seabed.height),
            albedo0=_hwc(seabed.albedo[0]),
            albedo2=_hwc(seabed.albedo[2]),
            size_m=tuple(seabed.size_m),
            texel_m=seabed.texel_m,
            newton_steps=self.newton_steps,
            wall=None if seabed.wall is None else _hwc(seabed.wall),
            wall_texel_m=seabed.wall_texel_m,
            walls_height_m=seabed.walls_height_m,
            surface_z_m=scene.water.surface_z_m,
            beta_per_m=scene.water.beta_per_m,
            veil_rgb=scene.water.veil_rgb,
            ambient_rgb=scene.water.ambient_rgb,
            tex_freq=np.stack([f.numpy() for f, _ in waves]).astype(np.float32),
            tex_phase=np.stack([p.numpy() for _, p in waves]).astype(np.float32),
        )
        self.cams: list[CameraState] = []
        for cam, lamps_T in zip(cameras, T_c_lamps):
            rays = pixel_rays(cam)
            lamps = [Lamp(T[:3, 3].copy(), T[:3, 2].copy()) for T in lamps_T]
            table = backscatter_table(rays, lamps, scene.water, scene.lights)  # [1, 3, N_D, h, w]
            table = np.ascontiguousarray(table[0].permute(2, 3, 1, 0).numpy())  # [h, w, N_D, 3]
            rt = np.ascontiguousarray(rays.reshape(-1, 3), dtype=np.float32)
            ray_len = np.linalg.norm(rt, axis=1).astype(np.float32)
            lamp_arr = np.array([[*l.p_c, *l.axis_c] for l in lamps], dtype=np.float32).reshape(-1, 6)
            idx = self.kernel.add_camera(
                rays_c=rt,
                ray_len=ray_len,
                width=cam.width,
                height=cam.height,
                fx=cam.fx,
                lamps=lamp_arr,
                lamp_rgb=scene.lights.colour_rgb,
                intensity=scene.lights.intensity,
                cone_half_angle_rad=math.radians(scene.lights.cone_half_angle_deg),
                bs_table=table,
                d_min_m=D_MIN_M,
                d_max_m=D_MAX_M,
            )
            self.cams.append(CameraState(cam, rt, ray_len, lamps, table, vignette(cam, ray_len, scene.render.vignetting), idx))
        # per animal, the kernel's float row: R_w_a (9), centre (3), semi-axes (3), tones (3 + 3)
        self._animal_rows = np.array(
            [[*a.T_w_a[:3, :3].reshape(-1), *a.T_w_a[:3, 3], *a.semi_axes_m, *a.tone_a, *a.tone_b] for a in animals], dtype=np.float32
        ).reshape(-1, 21)
        self._centres = np.array([a.T_w_a[:3, 3] for a in animals]).reshape(-1, 3)
        self._radii = np.array([a.bounding_radius_m for a in animals])
        self._appearance_index = np.full(len(animals), -1, dtype=np.int32)  # -1: procedural texture
        self.appearance_instances: list = [None] * len(animals)  # the UODD instance each animal wears
        if real_appearance and animals:
            floor_rgb = seabed.albedo[0][0].reshape(3, -1).mean(1).numpy().astype(np.float64)
            atlas, self._appearance_index, self.appearance_instances = animal_appearances(animals, appearance_seed, floor_rgb)
            if len(atlas):
                self.kernel.set_appearances(atlas)
        self.ambient_on = 1.0
        self.lamps_on = 1.0

    def _animals_in_view(self, cam: CameraModel, T_w_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The animals that may appear (nearest first) and the pixel rectangle each may cover."""
        H, W = cam.height, cam.width
        rows: list[int] = []
        rects: list[tuple[int, ...]] = []
        if len(self.animals):
            T_c_w = np.linalg.inv(T_w_c)
            p_c = self._centres @ T_c_w[:3, :3].T + T_c_w[:3, 3]
            uv, front = project(cam, p_c)
            for i in np.argsort(p_c[:, 2], kind="stable"):
                z, rad = p_c[i, 2], self._radii[i]
                if z < -rad or np.linalg.norm(p_c[i]) > T_MAX_M:
                    continue
                if z > rad + 0.01 and front[i]:
                    r_px = 1.6 * max(cam.fx, cam.fy) * rad / max(z - rad, 0.02) + 6
                    u0, v0 = uv[i]
                    c0, c1 = int(max(0, u0 - r_px)), int(min(W, u0 + r_px + 1))
                    r0, r1 = int(max(0, v0 - r_px)), int(min(H, v0 + r_px + 1))
                else:  # very close or straddling the image plane: test every pixel
                    c0, c1, r0, r1 = 0, W, 0, H
                if c0 >= c1 or r0 >= r1:
                    continue
                a = self.animals[i]
                rows.append(int(i))
                rects.append((CLASS_ID[a.cls], a.id, r0, r1, c0, c1, int(self._appearance_index[i])))
        return self._animal_rows[rows], np.array(rects, dtype=np.int32).reshape(-1, 7)

    def render(self, T_w_cams: list[np.ndarray], true_radiance: bool = False) -> list[RenderOut]:
        """One RenderOut per camera at the poses ``T_w_cams`` (world from camera, [4, 4]).

        ``true_radiance=True``: the radiance J of method.md M7, the scene as the camera would
        see it in clear water under the same light: the same ambient light and lamps reach each
        surface as in the water (the lamp-to-surface leg keeps its attenuation, as the light
        that arrives does), but the line of sight has no attenuation, no veil and no lamp
        backscatter; open water is black. Depth and instance ids are the same as without it.
        This is the target a reconstruction scores its radiance-corrected views against.
        """
        outs = []
        for cs, T_w_c in zip(self.cams, T_w_cams):
            af, ai = self._animals_in_view(cs.cam, T_w_c)
            rad, depth, inst = self.kernel.render(
                camera=cs.index,
                R_w_c=np.ascontiguousarray(T_w_c[:3, :3], dtype=np.float32),
                o_w=T_w_c[:3, 3].astype(np.float32),
                ambient_on=self.ambient_on,
                lamps_on=self.lamps_on,
                animals_f=af,
                animals_i=ai,
                true_radiance=true_radiance,
            )
            outs.append(RenderOut(rad, depth, inst))
        return outs
