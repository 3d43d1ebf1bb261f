"""Poses and the animal's box from an estimated run (``hvio reconstruct --run RUN``).

- Poses: the run's optimised trajectory (``trajectory_optimised.tum``, after loop closure) or
  its filter trajectory (``trajectory.tum``), T_w_b at the frame stamps (slerp between the two
  nearest poses; frames outside the estimate's span are not used), times the rig's calibrated
  T_b_c. Everything is rebuilt in the run's own world frame, so no ground truth enters.
- Box: the census's ``animals.csv`` row: its position in the run's world and its estimated
  length; the census gives no heading, so the box is gravity-aligned and square.
- Evaluation only (simulated sequences): the run's world is aligned onto the truth (position +
  yaw, as ``hvio eval census``) to find the true animal the census row is, for its true shape.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hybrid_vio.errors import InputError
from hybrid_vio.reconstruct.views import SpecimenBox

TRAJECTORIES = ("trajectory_optimised.tum", "trajectory.tum")
MATCH_RADIUS_M = 0.3  # the census evaluation's matching radius
BOX_HEIGHT_FRAC = 0.35  # half-height of the census box per metre of the animal's length


def run_trajectory(run_dir: Path):
    """(Trajectory, its file name) of the best estimate the run wrote."""
    from hybrid_vio.io.trajectory_formats import read_tum

    for name in TRAJECTORIES:
        if (run_dir / name).is_file():
            return read_tum(run_dir / name), name
    raise InputError(f"{run_dir}: no {' or '.join(TRAJECTORIES)} (not a run folder of hvio-run?)")


class RunPoses:
    """T_w_b of an estimated trajectory at any stamp inside it."""

    def __init__(self, traj) -> None:
        self.t_ns = np.asarray(traj.t_ns, dtype=np.int64)
        self.p_w = np.asarray(traj.p_w, dtype=np.float64)
        self._slerp = Slerp((self.t_ns - self.t_ns[0]) * 1e-9, Rotation.from_quat(traj.q_w_xyzw))

    def T_w_b(self, t_ns: int) -> np.ndarray | None:
        if len(self.t_ns) < 2 or not self.t_ns[0] <= t_ns <= self.t_ns[-1]:
            return None
        T = np.eye(4)
        T[:3, :3] = self._slerp([(t_ns - self.t_ns[0]) * 1e-9]).as_matrix()[0]
        T[:3, 3] = [np.interp(t_ns, self.t_ns, self.p_w[:, k]) for k in range(3)]
        return T


def census_row(run_dir: Path, census_id: int) -> dict:
    from hybrid_vio.census.run_files import read_animals_csv

    path = run_dir / "animals.csv"
    read_animals_csv(path)  # validates the file, with errors naming line and field
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["id"]) == census_id]
    if not rows:
        raise InputError(f"{path}: no animal with id {census_id}")
    r = rows[0]
    return {"id": census_id, "species": r["species"], "p_w": np.array([float(r[k]) for k in "xyz"]), "length_m": float(r["length_m"])}


def census_box(row: dict, margin: float = 1.6) -> SpecimenBox:
    L = row["length_m"]
    if not 0.01 <= L <= 2.0:
        raise InputError(f"animals.csv: animal {row['id']}: length_m {L} outside 0.01..2 m")
    half = np.array([L / 2, L / 2, BOX_HEIGHT_FRAC * L]) * margin
    return SpecimenBox(row["p_w"].copy(), np.eye(3), half)


def match_true_animal(run_dir: Path, traj_name: str, seq_dir: Path, row: dict) -> tuple[int | None, float | None]:
    """(true animal id, distance m) of the census row after aligning the run onto the truth."""
    import json

    from hybrid_vio.census.evaluate import run_alignment

    al, _ = run_alignment(run_dir, {"world_frame": traj_name}, seq_dir)
    p_gt = al.apply(row["p_w"][None], np.eye(3))[0][0]
    animals = json.loads((seq_dir / "animals.json").read_text())["animals"]
    cands = [(float(np.linalg.norm(np.array(a["p_w_m"]) - p_gt)), a["id"]) for a in animals if a["class"] == row["species"]]
    best = min(cands, default=None)
    if best is None or best[0] > MATCH_RADIUS_M:
        return None, best[0] if best else None
    return int(best[1]), best[0]
