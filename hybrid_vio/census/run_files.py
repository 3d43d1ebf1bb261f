"""A run folder's census files: animals.csv (header ``ANIMALS_HEADER``) and census.json."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError

ANIMALS_HEADER = ("id", "species", "x", "y", "z", "length_m", "observations", "first_seen_ns", "last_seen_ns", "depth_method")
DEPTH_METHODS = ("stereo", "landmarks", "plane")


@dataclass(frozen=True)
class CountedAnimals:
    species: np.ndarray  # [N] str
    p_w: np.ndarray  # [N, 3] m, the run's world frame (census.json world_frame)
    length_m: np.ndarray  # [N]
    observations: np.ndarray  # [N] int
    depth_method: np.ndarray  # [N] str

    def __len__(self) -> int:
        return int(self.p_w.shape[0])


def read_animals_csv(path: str | Path) -> CountedAnimals:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no animals.csv (was the run made with census.enabled?)")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or tuple(rows[0]) != ANIMALS_HEADER:
        raise InputError(f"{path}: header must be {','.join(ANIMALS_HEADER)}, got {','.join(rows[0]) if rows else '(empty)'}")
    sp, p, ln, obs, dm = [], [], [], [], []
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(ANIMALS_HEADER):
            raise InputError(f"{path}: line {k} has {len(r)} fields, expected {len(ANIMALS_HEADER)}")
        try:
            p.append([float(r[2]), float(r[3]), float(r[4])])
            ln.append(float(r[5]))
            obs.append(int(r[6]))
        except ValueError:
            raise InputError(f"{path}: line {k}: x, y, z, length_m, observations must be numbers, got {r[2:7]}") from None
        if r[9] not in DEPTH_METHODS:
            raise InputError(f"{path}: line {k}: depth_method '{r[9]}' is not one of {', '.join(DEPTH_METHODS)}")
        sp.append(r[1])
        dm.append(r[9])
    return CountedAnimals(
        np.array(sp, dtype=str),
        np.array(p, dtype=np.float64).reshape(-1, 3),
        np.array(ln, dtype=np.float64),
        np.array(obs, dtype=np.int64),
        np.array(dm, dtype=str),
    )


def read_census_json(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no census.json (was the run made with census.enabled?)")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not JSON ({exc})") from None
    for key in ("species", "coverage_area_m2", "world_frame"):
        if key not in doc:
            raise InputError(f"{path}: field '{key}' missing")
    return doc
