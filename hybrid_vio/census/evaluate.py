"""``hvio eval census``: a run's counted animals against the simulator's true animals.

Truth is the animals the camera actually saw: those with a box in cam0's annotations
(``mav0/cam0/annotations.json``, instance_id = the animal's id in animals.json) during the run,
with a box the census itself would use (side >= census.min_box_px, clear of the border by
census.border_px, nearer than census.max_depth_m; the run's config echo) in frames spanning at
least ``min_span_s``. The run's world is aligned
to the truth through its trajectory (the one census.json names; position + yaw on matched poses,
the 4 DoF a VIO cannot observe: SE3 leaves the roll about a straight lane free).
Counted and true animals of a species are matched one to one (Hungarian on distance within
``match_radius_m``); a counted animal left over within the radius of a matched true one is a
double count, any other left over a false positive; true ones left over are misses.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from hybrid_vio.census.run_files import read_animals_csv, read_census_json
from hybrid_vio.errors import InputError

DEFAULT_MATCH_RADIUS_M = 0.3
DEFAULT_MIN_SPAN_S = 0.6  # two census frames at the shipped min_keyframe_interval_s
KDE_STEP_M = 0.05


@dataclass(frozen=True)
class TrueAnimals:
    ids: np.ndarray  # [N] int
    species: np.ndarray  # [N] str
    p_w: np.ndarray  # [N, 3] m, the simulator's world


def _annotations(seq: Path):
    from hybrid_vio.io.asl import camera_from_sensor_yaml

    path = seq / "mav0" / "cam0" / "annotations.json"
    if not path.is_file():
        raise InputError(f"{path}: no annotations (a sequence made by hvio simulate has them)")
    return json.loads(path.read_text()), camera_from_sensor_yaml(seq / "mav0" / "cam0" / "sensor.yaml", "cam0")


def _camera_depths(seq: Path, cam, t_ns: np.ndarray, p_w: np.ndarray) -> np.ndarray:
    """Depth (camera z) of points p_w [N, 3] from cam0 at the true poses of stamps t_ns [N]."""
    from scipy.spatial.transform import Rotation

    from hybrid_vio.io.trajectory_formats import asl_groundtruth_csv, read_euroc_csv

    gt = read_euroc_csv(asl_groundtruth_csv(seq))
    i = np.clip(np.searchsorted(gt.t_ns, t_ns), 0, len(gt.t_ns) - 1)
    R_w_b = Rotation.from_quat(gt.q_w_xyzw[i]).as_matrix()
    T_b_c = np.asarray(cam.T_b_c, dtype=np.float64)
    R_w_c = R_w_b @ T_b_c[:3, :3]
    c_w = gt.p_w[i] + np.einsum("nij,j->ni", R_w_b, T_b_c[:3, 3])
    return np.einsum("nji,nj->ni", R_w_c, p_w - c_w)[:, 2]


def seen_animals(seq: str | Path, t_from_ns: int, t_to_ns: int, cfg: dict, min_span_s: float = DEFAULT_MIN_SPAN_S) -> TrueAnimals:
    """The animals of animals.json seen in cam0 between the two pipeline stamps: a box the census
    could use (side >= cfg min_box_px, clear of the border by border_px, nearer than max_depth_m)
    in frames spanning at least ``min_span_s``."""
    seq = Path(seq)
    apath = seq / "animals.json"
    if not apath.is_file():
        raise InputError(f"{apath}: no animals.json (--gt must be a sequence made by hvio simulate)")
    animals = {int(a["id"]): a for a in json.loads(apath.read_text())["animals"]}
    coco, cam = _annotations(seq)
    w = {im["id"]: (int(im["timestamp_ns"]) + int(cam.time_offset_ns), im["width"], im["height"]) for im in coco["images"]}
    rows = []
    for a in coco["annotations"]:
        t, width, height = w[a["image_id"]]
        x, y, bw, bh = a["bbox"]
        b = cfg["border_px"]
        if (
            t_from_ns <= t <= t_to_ns
            and min(bw, bh) >= cfg["min_box_px"]
            and x >= b
            and y >= b
            and x + bw <= width - b
            and y + bh <= height - b
        ):
            rows.append((int(a["instance_id"]), t))
    if not rows:
        return TrueAnimals(np.zeros(0, np.int64), np.zeros(0, dtype=str), np.zeros((0, 3)))
    ids, ts = np.array(rows, dtype=np.int64).T
    depth = _camera_depths(seq, cam, ts, np.array([animals[i]["p_w_m"] for i in ids], dtype=np.float64))
    near = depth <= cfg["max_depth_m"]
    seen = []
    for i in np.unique(ids[near]):
        t_i = ts[near & (ids == i)]
        if (t_i.max() - t_i.min()) * 1e-9 >= min_span_s:
            seen.append(int(i))
    seen = np.array(seen, dtype=np.int64)
    return TrueAnimals(
        seen,
        np.array([animals[i]["class"] for i in seen], dtype=str),
        np.array([animals[i]["p_w_m"] for i in seen], dtype=np.float64).reshape(-1, 3),
    )


def run_alignment(run: Path, census: dict, seq: Path):
    """The position + yaw alignment of the run's world (census.json's world_frame) onto the truth's."""
    from hybrid_vio.eval.alignment import align
    from hybrid_vio.eval.association import associate
    from hybrid_vio.io.trajectory_formats import asl_groundtruth_csv, read_euroc_csv, read_tum

    est = read_tum(run / census["world_frame"])
    gt = read_euroc_csv(asl_groundtruth_csv(seq))
    pairs = associate(gt, est)
    return align(pairs.p_est, pairs.p_gt, "posyaw"), est  # gravity is observed: 4 DoF (a straight lane leaves SE3 roll free)


def kernel_density(xy: np.ndarray, sigma_m: float, lo: np.ndarray, hi: np.ndarray):
    """Gaussian kernel density (animals per m^2) of points xy [N, 2] on a KDE_STEP_M grid over [lo, hi]."""
    gx = np.arange(lo[0], hi[0] + KDE_STEP_M, KDE_STEP_M)
    gy = np.arange(lo[1], hi[1] + KDE_STEP_M, KDE_STEP_M)
    X, Y = np.meshgrid(gx, gy)
    d = np.zeros_like(X)
    for p in xy:
        d += np.exp(-0.5 * ((X - p[0]) ** 2 + (Y - p[1]) ** 2) / sigma_m**2)
    return X, Y, d / (2 * np.pi * sigma_m**2)


def density_centre(xy: np.ndarray, sigma_m: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """Maximum of :func:`kernel_density`."""
    if len(xy) == 0:
        return None
    X, Y, d = kernel_density(xy, sigma_m, lo, hi)
    k = np.unravel_index(np.argmax(d), d.shape)
    return np.array([X[k], Y[k]])


def _match_species(p_counted: np.ndarray, p_true: np.ndarray, radius_m: float) -> dict:
    cost = (
        np.linalg.norm(p_counted[:, None, :] - p_true[None, :, :], axis=2)
        if len(p_counted) and len(p_true)
        else np.zeros((len(p_counted), len(p_true)))
    )
    big = 1e6
    rows, cols = linear_sum_assignment(np.where(cost <= radius_m, cost, big)) if cost.size else ([], [])
    pairs = [(r, c) for r, c in zip(rows, cols) if cost[r, c] <= radius_m]
    matched_c = {r for r, _ in pairs}
    matched_t = {c for _, c in pairs}
    doubles = sum(1 for r in range(len(p_counted)) if r not in matched_c and matched_t and cost[r, sorted(matched_t)].min() <= radius_m)
    return {
        "pairs": pairs,
        "errors": [float(cost[r, c]) for r, c in pairs],
        "double_counts": doubles,
        "false_positives": len(p_counted) - len(pairs) - doubles,
        "misses": len(p_true) - len(pairs),
    }


def _census_config(run: Path) -> dict:
    path = run / "run.json"
    if not path.is_file():
        raise InputError(f"{path}: no run.json (--run must be a run folder)")
    cfg = json.loads(path.read_text()).get("config", {}).get("census")
    if not cfg or not cfg.get("enabled"):
        raise InputError(f"{path}: config census.enabled is not true: the run made no census")
    return cfg


def evaluate_census(
    run: str | Path, seq: str | Path, match_radius_m: float = DEFAULT_MATCH_RADIUS_M, min_span_s: float = DEFAULT_MIN_SPAN_S
) -> dict:
    """The report of the module doc: per species true / counted / matched / double_counts /
    misses / false_positives / count_error_pct, position_rmse_m, density_centre_offset_m."""
    run, seq = Path(run), Path(seq)
    cfg = _census_config(run)
    census = read_census_json(run / "census.json")
    counted = read_animals_csv(run / "animals.csv")
    al, est = run_alignment(run, census, seq)
    truth = seen_animals(seq, int(est.t_ns[0]), int(est.t_ns[-1]), cfg, min_span_s)
    p_counted = al.apply(counted.p_w, np.eye(3))[0] if len(counted) else counted.p_w
    names = sorted(set(truth.species.tolist()) | set(counted.species.tolist()))
    species, errors = {}, []
    for name in names:
        pc, pt = p_counted[counted.species == name], truth.p_w[truth.species == name]
        m = _match_species(pc, pt, match_radius_m)
        errors += m["errors"]
        species[name] = {
            "true": int(len(pt)),
            "counted": int(len(pc)),
            "matched": len(m["pairs"]),
            "double_counts": m["double_counts"],
            "misses": m["misses"],
            "false_positives": m["false_positives"],
            "count_error_pct": 100.0 * (len(pc) - len(pt)) / len(pt) if len(pt) else None,
            "position_rmse_m": float(np.sqrt(np.mean(np.square(m["errors"])))) if m["errors"] else None,
        }
    offset = None
    if len(truth.ids) and len(counted):
        lo, hi = truth.p_w[:, :2].min(axis=0) - 1.0, truth.p_w[:, :2].max(axis=0) + 1.0
        c_true = density_centre(truth.p_w[:, :2], cfg["density_sigma_m"], lo, hi)
        c_run = density_centre(p_counted[:, :2], cfg["density_sigma_m"], lo, hi)
        offset = float(np.linalg.norm(c_true - c_run))
    return {
        "run": str(run),
        "gt": str(seq),
        "source": census.get("source", ""),
        "world_frame": census["world_frame"],
        "match_radius_m": match_radius_m,
        "min_span_s": min_span_s,
        "species": species,
        "true": int(len(truth.ids)),
        "counted": int(len(counted)),
        "double_counts": sum(s["double_counts"] for s in species.values()),
        "position_rmse_m": float(np.sqrt(np.mean(np.square(errors)))) if errors else None,
        "density_centre_offset_m": offset,
        "coverage_area_m2": census["coverage_area_m2"],
    }


def report_text(r: dict) -> str:
    lines = [
        f"census of {r['run']} against {r['gt']} ({r['source']}; world {r['world_frame']})",
        f"{'species':14s} {'true':>5s} {'counted':>7s} {'matched':>7s} {'double':>6s} {'misses':>6s} {'false+':>6s} {'err %':>7s}",
    ]
    for name, s in r["species"].items():
        err = f"{s['count_error_pct']:7.1f}" if s["count_error_pct"] is not None else "      -"
        lines.append(
            f"{name:14s} {s['true']:5d} {s['counted']:7d} {s['matched']:7d} {s['double_counts']:6d} "
            f"{s['misses']:6d} {s['false_positives']:6d} {err}"
        )
    rmse = f"{r['position_rmse_m']:.3f} m" if r["position_rmse_m"] is not None else "-"
    off = f"{r['density_centre_offset_m']:.2f} m" if r["density_centre_offset_m"] is not None else "-"
    lines.append(f"position RMSE {rmse}; density-centre offset {off}; coverage {r['coverage_area_m2']:.1f} m^2")
    return "\n".join(lines)
