"""Batch ray-casting renderer in torch: height-field floor (Newton steps on h with its exact
gradient), tank walls and water surface as planes, animals as analytic ellipsoids; shading and
water by hybrid_vio.sim.water; optics and sensor by hybrid_vio.sim.sensor.

Outputs per camera: linear radiance [3, H, W], depth along the optical axis [H, W] (inf where
nothing is hit), instance ids [H, W] (-1 = no animal). All cameras of a frame are cast as one
batch of rays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from hybrid_vio.data.rig import CameraModel
from hybrid_vio.sim.animals import Animal
from hybrid_vio.sim.camera import pixel_rays, project
from hybrid_vio.sim.config import LightsConfig, SceneConfig, WaterConfig
from hybrid_vio.sim.noise import hash_noise3
from hybrid_vio.sim.seabed import Seabed
from hybrid_vio.sim.sensor import vignette
from hybrid_vio.sim.water import Lamp, attenuate, backscatter_table, lookup_backscatter, spot

NEWTON_STEPS = 4
T_MAX_M = 40.0
SNELL_COS = math.cos(math.asin(1 / 1.33))  # Snell's window half angle 48.8 deg


@dataclass
class CameraState:
    cam: CameraModel
    rays_c: torch.Tensor  # [HW, 3] z = 1
    ray_len: torch.Tensor  # [HW]
    lamps: list[Lamp]
    bs_table: torch.Tensor
    vignette: torch.Tensor  # [H, W] lens fall-off (fixed per camera)


@dataclass
class RenderOut:
    radiance: torch.Tensor  # [3, H, W] linear, camera-sensor irradiance units
    depth_m: torch.Tensor  # [H, W] z in the optical frame, inf = none
    instance: torch.Tensor  # [H, W] int64 animal id, -1 = none


def _texture_freqs(seed: int, k: int, f_per_m: float) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    dirs = torch.randn(k, 3, generator=g)
    dirs = dirs / dirs.norm(dim=1, keepdim=True)
    mags = f_per_m * (0.6 + 0.8 * torch.rand(k, generator=g))
    return dirs * mags[:, None] * 2 * math.pi, torch.rand(k, generator=g) * 2 * math.pi


class Renderer:
    def __init__(self, scene: SceneConfig, cameras: list[CameraModel], T_c_lamps: list[list[np.ndarray]],
                 seabed: Seabed, animals: list[Animal]) -> None:
        self.scene = scene
        self.water: WaterConfig = scene.water
        self.lights: LightsConfig = scene.lights
        self.seabed = seabed
        self.animals = animals
        self.cams: list[CameraState] = []
        for cam, lamps_T in zip(cameras, T_c_lamps):
            rays = pixel_rays(cam)
            lamps = [Lamp(T[:3, 3].copy(), T[:3, 2].copy()) for T in lamps_T]
            table = backscatter_table(rays, lamps, scene.water, scene.lights)
            rt = torch.as_tensor(rays.reshape(-1, 3), dtype=torch.float32)
            self.cams.append(CameraState(cam, rt, rt.norm(dim=1), lamps,
                                         table, vignette(cam, rt, scene.render.vignetting)))
        self.beta = torch.tensor(scene.water.beta_per_m, dtype=torch.float32)
        self.ambient = torch.tensor(scene.water.ambient_rgb, dtype=torch.float32)
        self.lamp_rgb = torch.tensor(scene.lights.colour_rgb, dtype=torch.float32)
        self.tex_freqs = {c: _texture_freqs(100 + i, 24, f) for i, (c, f) in
                          enumerate([("sea_cucumber", 55.0), ("sea_urchin", 90.0), ("scallop", 40.0),
                                     ("starfish", 60.0)])}
        # Newton steps on the height field: a gentle floor converges in 2 (checked: residual
        # below 1 mm), relief with mounds needs 4
        self.newton_steps = 2 if scene.seabed.relief_m <= 0.1 else NEWTON_STEPS
        self.ambient_on = 1.0
        self.lamps_on = 1.0

    # ------------------------------------------------------------------ geometry
    def _floor(self, o: torch.Tensor, d: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """t along rays d (z=1 in the camera: t = depth) to the floor, and its normal; inf = miss."""
        sb = self.seabed
        sx, sy = sb.size_m
        down = d[:, 2] < -1e-4
        t = torch.where(down, (0.0 - o[:, 2]) / d[:, 2].clamp(max=-1e-4), torch.full_like(d[:, 2], T_MAX_M))
        t = t.clamp(0.02, T_MAX_M)
        grid_scale = torch.tensor([2.0 / sx, 2.0 / sy])
        hg = None
        for _ in range(self.newton_steps):
            x = o[:, :2] + t[:, None] * d[:, :2]
            g = (x * grid_scale - 1.0).view(1, 1, -1, 2)
            hg = F.grid_sample(sb.height, g, mode="bilinear", padding_mode="reflection", align_corners=False)[0, :, 0]
            f = o[:, 2] + t * d[:, 2] - hg[0]
            fp = d[:, 2] - hg[1] * d[:, 0] - hg[2] * d[:, 1]
            fp = torch.where(fp < -1e-4, fp, torch.full_like(fp, -1e-4))
            step = (f / fp).clamp(-0.3 * t, 0.3 * t)  # damped: no jumps across ridges to a far root
            t = (t - step).clamp(0.02, T_MAX_M)
        n = torch.stack([-hg[1], -hg[2], torch.ones_like(t)], dim=1)
        n = n / n.norm(dim=1, keepdim=True)
        t = torch.where(down & (t < T_MAX_M - 1e-3), t, torch.full_like(t, math.inf))
        return t, n

    def _walls(self, o: torch.Tensor, d: torch.Tensor):
        """Tank walls (planes x=0, x=sx, y=0, y=sy up to the wall height): t, normal, (u, v)."""
        sx, sy = self.seabed.size_m
        top = self.seabed.walls_height_m
        best = torch.full_like(d[:, 0], math.inf)
        n = torch.zeros_like(d)
        uv = torch.zeros(d.shape[0], 2)
        for axis, plane, normal in ((0, 0.0, (1, 0, 0)), (0, sx, (-1, 0, 0)), (1, 0.0, (0, 1, 0)), (1, sy, (0, -1, 0))):
            dd = d[:, axis]
            t = (plane - o[axis]) / torch.where(dd.abs() > 1e-6, dd, torch.full_like(dd, 1e-6))
            p = o + t[:, None] * d
            other = 1 - axis
            ok = (t > 0.02) & (p[:, 2] < top) & (p[:, other] >= -0.01) & \
                 (p[:, other] <= (sy if other == 1 else sx) + 0.01) & (t < best)
            best = torch.where(ok, t, best)
            n = torch.where(ok[:, None], torch.tensor(normal, dtype=torch.float32).expand_as(n), n)
            uv = torch.where(ok[:, None], torch.stack([p[:, other], p[:, 2]], 1), uv)
        return best, n, uv

    def _animals(self, cs: CameraState, T_w_c: np.ndarray, o: torch.Tensor, d: torch.Tensor, t_best: torch.Tensor):
        """Intersects the animals in view; returns per-ray (t, normal, albedo, id) where they win."""
        cam = cs.cam
        H, W = cam.height, cam.width
        n_rays = d.shape[0]
        ids = torch.full((n_rays,), -1, dtype=torch.int64)
        normal = torch.zeros(n_rays, 3)
        albedo = torch.zeros(n_rays, 3)
        if not self.animals:
            return t_best, normal, albedo, ids
        T_c_w = np.linalg.inv(T_w_c)
        centres = np.stack([a.T_w_a[:3, 3] for a in self.animals])
        radii = np.array([a.bounding_radius_m for a in self.animals])
        p_c = centres @ T_c_w[:3, :3].T + T_c_w[:3, 3]
        uv, front = project(cam, p_c)
        order = np.argsort(p_c[:, 2])
        for i in order:
            z = p_c[i, 2]
            if z < -radii[i] or (np.linalg.norm(p_c[i]) > T_MAX_M):
                continue
            if z > radii[i] + 0.01 and front[i]:
                r_px = 1.6 * max(cam.fx, cam.fy) * radii[i] / max(z - radii[i], 0.02) + 6
                u0, v0 = uv[i]
                c0, c1 = int(max(0, u0 - r_px)), int(min(W, u0 + r_px + 1))
                r0, r1 = int(max(0, v0 - r_px)), int(min(H, v0 + r_px + 1))
            else:  # very close or straddling the image plane: test every pixel
                c0, c1, r0, r1 = 0, W, 0, H
            if c0 >= c1 or r0 >= r1:
                continue
            rows = torch.arange(r0, r1)
            cols = torch.arange(c0, c1)
            idx = (rows[:, None] * W + cols[None, :]).reshape(-1)
            self._hit_animal(self.animals[i], o, d, idx, t_best, normal, albedo, ids)
        return t_best, normal, albedo, ids

    def _hit_animal(self, a: Animal, o, d, idx, t_best, normal, albedo, ids) -> None:
        R = torch.as_tensor(a.T_w_a[:3, :3], dtype=torch.float32)
        c = torch.as_tensor(a.T_w_a[:3, 3], dtype=torch.float32)
        s = torch.as_tensor(a.semi_axes_m, dtype=torch.float32)
        dl = (d[idx] @ R) / s
        ol = ((o - c) @ R) / s
        A = (dl * dl).sum(1)
        B = 2 * (dl * ol).sum(1)
        C = (ol * ol).sum() - 1.0
        disc = B * B - 4 * A * C
        hit = disc > 0
        t = (-B - torch.sqrt(disc.clamp(min=0))) / (2 * A)
        q = ol + t[:, None] * dl  # on the unit sphere
        if a.cls == "sea_urchin":
            # spiny fringe: rays passing within 1.35 radii hit a spine where a spiky mask allows
            tc = -(dl * ol).sum(1) / A
            qc = ol + tc[:, None] * dl
            rmin = qc.norm(dim=1)
            dirn = qc / rmin[:, None].clamp(min=1e-6)
            fr, ph = self.tex_freqs["sea_urchin"]
            spikes = hash_noise3(dirn * 0.07, fr, ph)
            fringe = (~hit) & (rmin < 1.55) & (spikes > 0.1 + 1.5 * (rmin - 1.0))
            t = torch.where(fringe, tc, t)
            q = torch.where(fringe[:, None], dirn, q)
            hit = hit | fringe
        if a.cls == "starfish":
            phi = torch.atan2(q[:, 1], q[:, 0])
            rr = q[:, :2].norm(dim=1)
            arm = 0.28 + 0.72 * torch.cos(2.5 * phi).abs() ** 2.5
            hit = hit & (rr < arm) & (q[:, 2] > -0.2)
        win = hit & (t > 0.02) & (t < t_best[idx])
        if not bool(win.any()):
            return
        sel = idx[win]
        q = q[win]
        n = (q / s) @ R.T
        n = n / n.norm(dim=1, keepdim=True)
        p_local = q * s  # metres, animal frame
        albedo[sel] = self._animal_albedo(a, q, p_local)
        normal[sel] = n
        t_best[sel] = t[win]
        ids[sel] = a.id

    def _animal_albedo(self, a: Animal, q: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
        ta = torch.tensor(a.tone_a)
        tb = torch.tensor(a.tone_b)
        fr, ph = self.tex_freqs[a.cls]
        nse = hash_noise3(p, fr, ph)
        if a.cls == "sea_cucumber":
            warts = (nse > 0.25).float()[:, None]  # papillae: bright tips, dark bases
            pits = (nse < -0.6).float()[:, None]
            m = torch.clamp(0.5 + 0.8 * hash_noise3(p * 0.3, fr, ph), 0, 1)[:, None]
            out = ta * (1 - m) + tb * m
            out = out * (1 - 0.6 * pits) + 0.5 * warts * ta
            belly = (q[:, 2] < -0.2).float()[:, None]  # paler underside seen at the edges
            return out * (1 - 0.3 * belly) + 0.3 * belly * ta * 1.4
        if a.cls == "sea_urchin":
            return ta * (1 + 0.6 * nse.clamp(min=0))[:, None] + tb * (nse > 0.8).float()[:, None]
        if a.cls == "scallop":
            phi = torch.atan2(q[:, 1], q[:, 0] + 1.1)  # ribs radiate from the hinge at -x
            rr = torch.sqrt((q[:, 0] + 1.1) ** 2 + q[:, 1] ** 2)
            ribs = 0.5 + 0.5 * torch.sin(phi * 34)
            rings = 0.5 + 0.5 * torch.sin(rr * 30 + 2 * nse)
            m = (0.55 * ribs + 0.25 * rings)[:, None]
            return ta * (1 - m) + tb * m
        # starfish: papulae dots on an orange body
        m = (nse > 0.5).float()[:, None]
        return ta * (1 - 0.5 * m) + tb * 0.5 * m

    # ------------------------------------------------------------------ shading
    def render(self, T_w_cams: list[np.ndarray]) -> list[RenderOut]:
        outs = []
        for cs, T_w_c in zip(self.cams, T_w_cams):
            outs.append(self._render_camera(cs, T_w_c))
        return outs

    def _render_camera(self, cs: CameraState, T_w_c: np.ndarray) -> RenderOut:
        cam = cs.cam
        H, W = cam.height, cam.width
        R = torch.as_tensor(T_w_c[:3, :3], dtype=torch.float32)
        o = torch.as_tensor(T_w_c[:3, 3], dtype=torch.float32)
        d = cs.rays_c @ R.T  # [HW, 3], camera z component 1 -> t = depth
        t, n = self._floor(o[None].expand_as(d), d)
        kind = torch.zeros_like(t, dtype=torch.int64)  # 0 floor, 1 wall, 2 surface, 3 open water
        uv = None
        if self.seabed.walls_height_m > 0:
            # a wall can come first only if the floor hit is outside the tank (the tank is convex)
            sx, sy = self.seabed.size_m
            xf = o[:2] + torch.where(torch.isfinite(t), t, torch.full_like(t, T_MAX_M))[:, None] * d[:, :2]
            cand = torch.nonzero(~((xf[:, 0] > 0) & (xf[:, 0] < sx) & (xf[:, 1] > 0) & (xf[:, 1] < sy))).squeeze(1)
            uv = torch.zeros(d.shape[0], 2)
            if cand.numel():
                tw, nw, uvw = self._walls(o, d[cand])
                wall = tw < t[cand]
                wi = cand[wall]
                t[wi] = tw[wall]
                n[wi] = nw[wall]
                uv[wi] = uvw[wall]
                kind[wi] = 1
        up = d[:, 2] > 1e-4
        ts = torch.where(up, (self.water.surface_z_m - o[2]) / d[:, 2].clamp(min=1e-4), torch.full_like(t, math.inf))
        surf = ts < t
        t = torch.where(surf, ts, t)
        kind = torch.where(surf, torch.full_like(kind, 2), kind)
        t, n_a, alb_a, ids = self._animals(cs, T_w_c, o, d, t)
        is_animal = ids >= 0
        n = torch.where(is_animal[:, None], n_a, n)
        kind = torch.where(torch.isinf(t), torch.full_like(kind, 3), kind)
        hit = torch.isfinite(t)
        tt = torch.where(hit, t, torch.zeros_like(t))
        X = o + tt[:, None] * d
        dist = t * cs.ray_len
        # albedo of the floor (two mip levels, blended by the pixel's footprint) and walls
        albedo = self._floor_albedo(X, dist, n, d / cs.ray_len[:, None], cam.fx)
        if uv is not None and self.seabed.wall is not None:
            wall_alb = self._wall_albedo(uv)
            albedo = torch.where((kind == 1)[:, None], wall_alb, albedo)
        albedo = torch.where(is_animal[:, None], alb_a, albedo)
        # irradiance: ambient hemisphere + lamps
        E = self.ambient_on * self.ambient[None] * (0.5 + 0.5 * n[:, 2:3]).clamp(min=0.05)
        if self.lamps_on > 0 and self.lights.intensity > 0:
            Xc = (X - o) @ R  # camera frame
            nc = n @ R
            for lamp in cs.lamps:
                L = Xc - torch.as_tensor(lamp.p_c, dtype=torch.float32)
                rl = L.norm(dim=1).clamp(min=0.03)
                Ld = L / rl[:, None]
                sp = spot(Ld @ torch.as_tensor(lamp.axis_c, dtype=torch.float32), self.lights.cone_half_angle_deg)
                lam = (-(Ld * nc).sum(1)).clamp(min=0)
                e = self.lamps_on * self.lights.intensity * sp * lam / rl ** 2
                E = E + e[:, None] * self.lamp_rgb[None] * torch.exp(-self.beta[None] * rl[:, None])
        J = albedo * E
        # the water surface seen from below: Snell's window bright, total reflection outside
        if bool(surf.any()):
            cos_up = (d[:, 2] / cs.ray_len).clamp(0, 1)
            sky = torch.where(cos_up > SNELL_COS, 2.0, 0.25)[:, None] * self.ambient[None] * self.ambient_on
            J = torch.where(surf[:, None], sky, J)
        J = torch.where(hit[:, None], J, torch.zeros_like(J))
        I = attenuate(J.T.reshape(3, H, W), dist.reshape(H, W), self.water)
        veil_scale = self.ambient_on
        if veil_scale != 1.0:  # the veil is ambient light scattered: it dims with it
            B = torch.tensor(self.water.veil_rgb).view(3, 1, 1)
            T = torch.exp(-self.beta.view(3, 1, 1) * dist.reshape(1, H, W))
            I = I - (1 - veil_scale) * B * (1 - T)
        if self.lamps_on > 0 and self.lights.intensity > 0:
            I = I + self.lamps_on * lookup_backscatter(cs.bs_table, dist.reshape(H, W), H, W)
        depth = t.reshape(H, W)
        return RenderOut(I, depth, ids.reshape(H, W))

    def _floor_albedo(self, X, dist, n, dir_unit, fx) -> torch.Tensor:
        sb = self.seabed
        sx, sy = sb.size_m
        g = torch.stack([X[:, 0] / sx * 2 - 1, X[:, 1] / sy * 2 - 1], 1).view(1, 1, -1, 2)
        cos_inc = (-(dir_unit * n).sum(1)).abs().clamp(min=0.2)
        foot = dist.nan_to_num(posinf=T_MAX_M) / fx / cos_inc  # metres per pixel on the surface
        lod = torch.log2((foot / sb.texel_m).clamp(min=1.0))
        a0 = F.grid_sample(sb.albedo[0], g, mode="bilinear", padding_mode="reflection", align_corners=False)[0, :, 0]
        a2 = F.grid_sample(sb.albedo[2], g, mode="bilinear", padding_mode="reflection", align_corners=False)[0, :, 0]
        w = (lod / 2.0).clamp(0, 1)[None]
        return (a0 * (1 - w) + a2 * w).T

    def _wall_albedo(self, uv) -> torch.Tensor:
        sb = self.seabed
        span = sb.wall.shape[-1] * sb.wall_texel_m
        g = ((uv % span) / span * 2 - 1).view(1, 1, -1, 2)
        return F.grid_sample(sb.wall, g, mode="bilinear", padding_mode="border", align_corners=False)[0, :, 0].T
