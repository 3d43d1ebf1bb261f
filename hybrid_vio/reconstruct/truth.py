"""The true shape of a simulated animal above the floor, the reference of the morphometrics.

The simulator's ``size_m`` (animals.json) is the animal's unit box: length and width are the
silhouette's extent along the animal's x and y, height is 2 c with c the z semi-axis. What the
ray caster draws inside that box is a height field resting on the floor: for an animal wearing
a UODD instance ``z = c (-0.5 + 1.5 h(u, v))`` on its silhouette (hybrid_vio.sim.appearance),
for a procedural one the ellipsoid; the centre sits 0.55 c above the floor, so the shell's top
is about 1.55 c above the sediment and ``2 c`` is not a height anyone can measure from above.
Here the same surface is sampled (read-only use of the simulator's maps) and measured the way
the reconstruction measures: length and width of the silhouette, height of the top above the
floor under the animal, volume between the surface and the floor.
"""

from __future__ import annotations

import numpy as np

N_SAMPLES = 64  # across the animal's top view (the appearance maps' resolution)


def _surface_unit(world, animal) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, z) of the upper surface in the animal's unit frame on a grid, and its mask."""
    n = N_SAMPLES
    g = (np.arange(n) + 0.5) / n * 2 - 1
    u, v = np.meshgrid(g, g)
    r = world.renderer
    k = int(r._appearance_index[animal.id]) if r is not None else -1
    if k >= 0:
        from hybrid_vio.sim.appearance import animal_appearances

        floor_rgb = world.seabed.albedo[0][0].reshape(3, -1).mean(1).numpy().astype(np.float64)
        atlas, _, _ = animal_appearances(world.animals, world.seed, floor_rgb)
        h = atlas[k][..., 3].astype(np.float64)  # rows v, columns u, as the ray caster reads it
        inside = h > 0.02
        return u, v, np.where(inside, -0.5 + 1.5 * h, np.nan), inside
    inside = u**2 + v**2 < 1
    return u, v, np.where(inside, np.sqrt(np.clip(1 - u**2 - v**2, 0, None)), np.nan), inside


def true_dimensions(world, animal_id: int) -> dict:
    """length_m, width_m (silhouette extent along the animal's x, y), height_m (top above the
    floor under the animal), volume_m3 (between the surface and the floor), as measured."""
    import torch

    a = world.animals[animal_id]
    u, v, z, inside = _surface_unit(world, a)
    s = a.semi_axes_m
    local = np.stack([u * s[0], v * s[1], np.nan_to_num(z) * s[2]], -1)[inside]
    p_w = local @ a.T_w_a[:3, :3].T + a.T_w_a[:3, 3]
    floor = world.seabed.height_at(torch.as_tensor(p_w[:, :2], dtype=torch.float32)).numpy().astype(np.float64)
    above = p_w[:, 2] - floor
    cell = (2 * s[0] / N_SAMPLES) * (2 * s[1] / N_SAMPLES)
    step = 2.0 / N_SAMPLES
    return {
        "length_m": float((u[inside].max() - u[inside].min() + step) * s[0]),
        "width_m": float((v[inside].max() - v[inside].min() + step) * s[1]),
        "height_m": float(above.max()),
        "volume_m3": float(np.clip(above, 0, None).sum() * cell),
        "size_m": {k: float(x) for k, x in zip(("length", "width", "height"), 2 * s)},
        "method": "the simulator's surface of the animal (worn relief map or ellipsoid) sampled on a "
        f"{N_SAMPLES}x{N_SAMPLES} grid over its top view; height and volume above the floor's height field",
    }
