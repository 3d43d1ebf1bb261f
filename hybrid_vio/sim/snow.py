"""Marine snow: particles fixed in the world (a periodic 4 m cell, so they stay put as the
vehicle moves, like real suspended matter), lit by the lamps and the ambient light, drawn as
soft splats whose size grows when out of focus near the lens. They are what a tracker must
learn to reject: bright, moving relative to the floor, close to the camera.
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_vio.sim.kernels import native as _native

CELL_M = 4.0


class MarineSnow:
    def __init__(self, density_per_m3: float, seed: int) -> None:
        rng = np.random.default_rng([seed, 99])
        n = int(round(density_per_m3 * CELL_M**3))
        self.p_cell = rng.uniform(0.0, CELL_M, (n, 3))
        self.size_m = rng.uniform(0.0007, 0.003, n)
        self.brightness = rng.uniform(0.4, 1.0, n)

    def render(
        self,
        cam,
        T_w_c: np.ndarray,
        lamps,
        lights,
        water,
        ambient_on: float,
        lamps_on: float,
        depth: np.ndarray,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Adds the particles in front of the scene (depth [H, W], inf = open water) to ``out``
        [3, H, W] float32 linear radiance (a new zero image when None) and returns it.

        Each particle: ambient light plus every lamp (spot, inverse square, attenuation on the
        lamp leg), attenuated on the way to the camera, its radiance scaled with its solid angle
        over the pixel's; a bilinear splat (pixel centres at integer coordinates, as in
        project()); within 0.5 m of the lens defocused (blurred at quarter resolution, energy
        kept). The per-particle work is the C++ kernel (sim_cpp/src/snow.cpp)."""
        if out is None:
            out = np.zeros((3, cam.height, cam.width), dtype=np.float32)
        if len(self.p_cell) == 0:
            return out
        lamp_arr = np.array([[*l.p_c, *l.axis_c] for l in lamps], dtype=np.float64).reshape(-1, 6)
        _native.add_marine_snow(
            out=out,
            depth=np.ascontiguousarray(depth, dtype=np.float32),
            p_cell=self.p_cell,
            size_m=self.size_m,
            brightness=self.brightness,
            cell_m=CELL_M,
            width=cam.width,
            height=cam.height,
            fx=cam.fx,
            fy=cam.fy,
            cx=cam.cx,
            cy=cam.cy,
            model=cam.distortion_model,
            distortion=list(cam.distortion),
            T_w_c=np.ascontiguousarray(T_w_c, dtype=np.float64),
            beta_per_m=tuple(water.beta_per_m),
            ambient_rgb=tuple(water.ambient_rgb),
            intensity=lights.intensity,
            cone_half_angle_rad=math.radians(lights.cone_half_angle_deg),
            lamps=lamp_arr,
            ambient_on=ambient_on,
            lamps_on=lamps_on,
        )
        return out
