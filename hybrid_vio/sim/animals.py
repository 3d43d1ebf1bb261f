"""Benthic animals as analytic shapes lying on the floor, with procedural texture.

Each animal is an ellipsoid in its own frame (x along the body, z up from the floor), with
class-specific shape and appearance: sea cucumbers are long, warty, brown-ochre; sea urchins
are dark spheres with a spiny fringe; scallops are flat ribbed fans; starfish are flat
five-armed stars (an ellipsoid clipped by a star outline). Sizes follow the ranch species
(Apostichopus japonicus 10-25 cm, Strongylocentrotus urchins 5-10 cm, Patinopecten scallops
8-14 cm, Asterias starfish 10-20 cm).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

CLASSES = ("sea_cucumber", "sea_urchin", "scallop", "starfish")
CLASS_ID = {c: i for i, c in enumerate(CLASSES)}  # = the detector's UODD ids (0, 1, 2) + starfish 3

# per class: (length range m, width/length, height/length), linear albedo of the two tones
_SHAPE = {
    "sea_cucumber": ((0.12, 0.24), 0.32, 0.26),
    "sea_urchin": ((0.05, 0.09), 1.0, 0.62),
    "scallop": ((0.08, 0.14), 0.92, 0.22),
    "starfish": ((0.10, 0.20), 1.0, 0.12),
}
_TONES = {
    "sea_cucumber": ((0.50, 0.36, 0.16), (0.12, 0.08, 0.04)),
    "sea_urchin": ((0.025, 0.025, 0.03), (0.12, 0.08, 0.10)),
    "scallop": ((0.85, 0.75, 0.62), (0.55, 0.36, 0.28)),
    "starfish": ((0.78, 0.36, 0.12), (0.55, 0.18, 0.10)),
}


@dataclass(frozen=True)
class Animal:
    id: int
    cls: str
    T_w_a: np.ndarray  # [4, 4] animal frame in the world (origin = ellipsoid centre)
    semi_axes_m: np.ndarray  # [3] ellipsoid semi-axes along the animal's x, y, z
    tone_a: tuple[float, float, float]
    tone_b: tuple[float, float, float]

    @property
    def class_id(self) -> int:
        return CLASS_ID[self.cls]

    @property
    def bounding_radius_m(self) -> float:
        # the urchin's spiny fringe; the others: the box [-1, 1]^2 x [-0.5, 1] (unit frame) that
        # holds a worn instance's relief
        if self.cls == "sea_urchin":
            return float(self.semi_axes_m.max() * 1.6)
        return float(np.linalg.norm(self.semi_axes_m) * 1.02)

    def to_json(self) -> dict:
        return {
            "id": self.id,
            "class": self.cls,
            "category_id": self.class_id,
            "T_w_animal": [[float(v) for v in row] for row in self.T_w_a],
            "p_w_m": [float(v) for v in self.T_w_a[:3, 3]],
            "size_m": {
                "length": float(2 * self.semi_axes_m[0]),
                "width": float(2 * self.semi_axes_m[1]),
                "height": float(2 * self.semi_axes_m[2]),
            },
            "extent_m": [float(2 * v) for v in self.semi_axes_m],
        }


def place_animals(
    counts: dict[str, int],
    size_m: tuple[float, float],
    height_at,
    seed: int,
    clustered: bool = True,
    margin_m: float = 0.8,
    first_patch_xy=None,
) -> list[Animal]:
    """Animals on the floor, in ranch-like patches when ``clustered``, never interpenetrating.

    ``height_at(xy [N, 2]) -> z [N]`` gives the floor height; animals rest on it.
    ``first_patch_xy``: centre of one patch (the simulator puts it just ahead of the start of
    the survey, so that even a seconds-long run sees animals).
    """
    rng = np.random.default_rng([seed, 4242])
    sx, sy = size_m
    centres = rng.uniform([margin_m + 1, margin_m + 0.5], [sx - margin_m - 1, sy - margin_m - 0.5], (6, 2))
    if first_patch_xy is not None:
        centres[0] = first_patch_xy
    out: list[Animal] = []
    placed: list[tuple[np.ndarray, float]] = []
    for cls in CLASSES:
        for _ in range(counts.get(cls, 0)):
            (lo, hi), wr, hr = _SHAPE[cls]
            length = rng.uniform(lo, hi)
            semi = np.array([length / 2, length * wr / 2, length * hr / 2])
            for _try in range(200):
                if clustered:
                    c = centres[rng.integers(len(centres))]
                    xy = c + rng.normal(0, 0.8, 2)
                else:
                    xy = rng.uniform([margin_m, margin_m], [sx - margin_m, sy - margin_m])
                if not (margin_m <= xy[0] <= sx - margin_m and margin_m <= xy[1] <= sy - margin_m):
                    continue
                if all(np.linalg.norm(xy - q) > r + semi[0] * 1.1 for q, r in placed):
                    break
            placed.append((xy, semi[0]))
            yaw = rng.uniform(-math.pi, math.pi)
            tilt = rng.normal(0, 0.08, 2) if cls != "starfish" else rng.normal(0, 0.03, 2)
            R = Rotation.from_euler("ZYX", [yaw, tilt[0], tilt[1]]).as_matrix()
            z_floor = float(height_at(xy[None])[0])
            T = np.eye(4)
            T[:3, :3] = R
            # sunk a little into the sediment, as animals lie on it
            T[:3, 3] = [xy[0], xy[1], z_floor + semi[2] * (0.55 if cls != "sea_urchin" else 0.75)]
            a, b = _TONES[cls]
            jitter = rng.uniform(0.8, 1.2)
            out.append(Animal(len(out), cls, T, semi, tuple(float(v) * jitter for v in a), tuple(float(v) * jitter for v in b)))
    return out


def write_animals_json(path, animals: list[Animal], scene: str, seed: int, worn: list | None = None) -> None:
    """``worn``: per animal the UODD instance it wears (hybrid_vio.sim.appearance) or None."""
    import os

    docs = [a.to_json() for a in animals]
    for d, inst in zip(docs, worn or [None] * len(animals)):
        d["appearance"] = (
            {"source": "uodd_train", "annotation_id": inst.ann_id, "image": inst.file_name}
            if inst is not None
            else {"source": "procedural"}
        )
    doc = {"scene": scene, "seed": seed, "frame": "world (z up), metres", "classes": {c: i for c, i in CLASS_ID.items()}, "animals": docs}
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)
    os.replace(tmp, path)
