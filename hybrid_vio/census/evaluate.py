"""``hvio eval census``: a run's counted animals against the simulator's true animals.

Truth is the animals the camera actually saw: those with a box in cam0's annotations
(``mav0/cam0/annotations.json``, instance_id = the animal's id in animals.json) during the run,
at least ``min_frames`` times with a box the census itself would use (side >= census.min_box_px,
clear of the border by census.border_px, from the run's config echo). The run's world is aligned
to the truth through its trajectory (the one census.json names, SE3 Umeyama on matched poses).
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
DEFAULT_MIN_FRAMES = 2
KDE_STEP_M = 0.05


@dataclass(frozen=True)
class TrueAnimals:
    ids: np.ndarray  # [N] int
    species: np.ndarray  # [N] str
    p_w: np.ndarray  # [N, 3] m, the simulator's world


def _annotations(seq: Path) -> tuple[dict, int]:
    from hybrid_vio.io.asl import camera_from_sensor_yaml

    path = seq / "mav0" / "cam0" / "annotations.json"
    if not path.is_file():
        raise InputError(f"{path}: no annotations (a sequence made by hvio simulate has them)")
    cam = camera_from_sensor_yaml(seq / "mav0" / "cam0" / "sensor.yaml", "cam0")
    return json.loads(path.read_text()), int(cam.time_offset_ns)


def seen_animals(
    seq: str | Path, t_from_ns: int, t_to_ns: int, min_box_px: float, border_px: float, min_frames: int = DEFAULT_MIN_FRAMES
) -> TrueAnimals:
    """The animals of animals.json seen in cam0 between the two pipeline stamps (see the module doc)."""
    seq = Path(seq)
    apath = seq / "animals.json"
    if not apath.is_file():
        raise InputError(f"{apath}: no animals.json (--gt must be a sequence made by hvio simulate)")
    animals = {int(a["id"]): a for a in json.loads(apath.read_text())["animals"]}
    coco, offset_ns = _annotations(seq)
    w = {im["id"]: (int(im["timestamp_ns"]) + offset_ns, im["width"], im["height"]) for im in coco["images"]}
    frames: dict[int, int] = {}
    for a in coco["annotations"]:
        t, width, height = w[a["image_id"]]
        x, y, bw, bh = a["bbox"]
        if not (t_from_ns <= t <= t_to_ns) or min(bw, bh) < min_box_px:
            continue
        if x < border_px or y < border_px or x + bw > width - border_px or y + bh > height - border_px:
            continue
        frames[int(a["instance_id"])] = frames.get(int(a["instance_id"]), 0) + 1
    ids = np.array(sorted(i for i, n in frames.items() if n >= min_frames), dtype=np.int64)
    return TrueAnimals(
        ids,
        np.array([animals[i]["class"] for i in ids], dtype=str),
        np.array([animals[i]["p_w_m"] for i in ids], dtype=np.float64).reshape(-1, 3),
    )


def run_alignment(run: Path, census: dict, seq: Path):
    """The SE3 alignment of the run's world (census.json's world_frame) onto the truth's."""
    from hybrid_vio.eval.alignment import align
    from hybrid_vio.eval.association import associate
    from hybrid_vio.io.trajectory_formats import asl_groundtruth_csv, read_euroc_csv, read_tum

    est = read_tum(run / census["world_frame"])
    gt = read_euroc_csv(asl_groundtruth_csv(seq))
    pairs = associate(gt, est)
    return align(pairs.p_est, pairs.p_gt, "se3"), est


def density_centre(xy: np.ndarray, sigma_m: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """Maximum of a Gaussian kernel density of points xy [N, 2] on a KDE_STEP_M grid over [lo, hi]."""
    if len(xy) == 0:
        return None
    gx = np.arange(lo[0], hi[0] + KDE_STEP_M, KDE_STEP_M)
    gy = np.arange(lo[1], hi[1] + KDE_STEP_M, KDE_STEP_M)
    X, Y = np.meshgrid(gx, gy)
    d = np.zeros_like(X)
    for p in xy:
        d += np.exp(-0.5 * ((X - p[0]) ** 2 + (Y - p[1]) ** 2) / sigma_m**2)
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
    run: str | Path, seq: str | Path, match_radius_m: float = DEFAULT_MATCH_RADIUS_M, min_frames: int = DEFAULT_MIN_FRAMES
) -> dict:
    """The report of the module doc: per species true / counted / matched / double_counts /
    misses / false_positives / count_error_pct, position_rmse_m, density_centre_offset_m."""
    run, seq = Path(run), Path(seq)
    cfg = _census_config(run)
    census = read_census_json(run / "census.json")
    counted = read_animals_csv(run / "animals.csv")
    al, est = run_alignment(run, census, seq)
    truth = seen_animals(seq, int(est.t_ns[0]), int(est.t_ns[-1]), cfg["min_box_px"], cfg["border_px"], min_frames)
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
        "min_frames": min_frames,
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
