"""Absolute and relative trajectory errors of matched, aligned poses (evo's definitions).

ATE (evo's APE): per match k, translation error ``||p_est_k - p_gt_k||`` (m) and rotation
error, the angle of ``R_est_k^T R_gt_k`` (rad).

RPE: for index pairs (i, j) of the matches, ``E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)`` with Q the
ground truth and P the estimate (TUM RGB-D benchmark); translation error ``||t(E)||`` (m),
rotation error ``angle(R(E))`` (rad). Pairs follow evo's consecutive-pair rule (all_pairs off):
- by frames, delta d: (0, d), (d, 2d), ... over the matched poses;
- by distance, delta D metres: walk the poses accumulating the travelled path from the last
  chosen pose; a pose is chosen once the sum reaches D, and consecutive chosen poses pair up.
  The path is that of the estimate (evo's default) unless ``pairs_from="gt"``.

Statistics (:class:`ErrorStats`): rmse, mean, median, std (population, as numpy/evo), min, max,
sse, count.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.eval.association import PosePair


@dataclass(frozen=True)
class ErrorStats:
    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    sse: float
    count: int

    @staticmethod
    def of(errors: np.ndarray) -> ErrorStats:
        e = np.asarray(errors, dtype=np.float64)
        if e.size == 0:
            raise InputError("no errors to summarise (empty set of pose pairs)")
        sq = e * e
        return ErrorStats(
            float(np.sqrt(sq.mean())),
            float(e.mean()),
            float(np.median(e)),
            float(e.std()),
            float(e.min()),
            float(e.max()),
            float(sq.sum()),
            int(e.size),
        )

    def as_dict(self) -> dict:
        return asdict(self)


def rotation_angle_rad(R: np.ndarray) -> np.ndarray:
    """Angle of each rotation matrix [N, 3, 3] (the norm of its rotation vector), in [0, pi].

    atan2(|skew part|, trace - 1) is accurate near 0 and near pi, unlike arccos of the trace.
    """
    c = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0  # 2 cos(theta)
    s = np.sqrt((R[:, 2, 1] - R[:, 1, 2]) ** 2 + (R[:, 0, 2] - R[:, 2, 0]) ** 2 + (R[:, 1, 0] - R[:, 0, 1]) ** 2)
    return np.arctan2(s, c)  # s = 2 sin(theta) >= 0


@dataclass(frozen=True)
class AteResult:
    t_ns: np.ndarray  # [N] ground-truth stamps
    trans_err_m: np.ndarray  # [N]
    rot_err_rad: np.ndarray  # [N]
    trans: ErrorStats
    rot: ErrorStats


def ate(pair: PosePair) -> AteResult:
    """Absolute trajectory error of an (already aligned) pose pair."""
    trans = np.linalg.norm(pair.p_est - pair.p_gt, axis=1)
    rot = rotation_angle_rad(np.transpose(pair.R_est, (0, 2, 1)) @ pair.R_gt)
    return AteResult(pair.t_ns, trans, rot, ErrorStats.of(trans), ErrorStats.of(rot))


def pairs_by_frames(n: int, delta: int) -> np.ndarray:
    """[K, 2] index pairs (i, i + delta) of consecutive blocks."""
    if int(delta) != delta or delta < 1:
        raise InputError(f"RPE delta in frames must be an integer >= 1, got {delta}")
    ids = np.arange(0, n, int(delta), dtype=np.int64)
    return np.stack([ids[:-1], ids[1:]], axis=1)


def pairs_by_distance(p: np.ndarray, delta_m: float) -> np.ndarray:
    """[K, 2] index pairs whose travelled path just reaches ``delta_m`` (evo's rule)."""
    if not (np.isfinite(delta_m) and delta_m > 0):
        raise InputError(f"RPE delta in metres must be > 0, got {delta_m}")
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)  # seg[k]: path from pose k to pose k + 1
    ids = [0]
    start, chunk = 0, 64
    n_seg = seg.shape[0]
    while start < n_seg:
        # Sum from the last chosen pose in order (as a running sum does), a chunk at a time.
        stop = min(n_seg, start + chunk)
        acc = np.cumsum(seg[start:stop])
        hit = np.flatnonzero(acc >= delta_m)
        while hit.size == 0 and stop < n_seg:
            stop = min(n_seg, start + 2 * (stop - start))
            acc = np.cumsum(seg[start:stop])
            hit = np.flatnonzero(acc >= delta_m)
        if hit.size == 0:
            break
        j = start + int(hit[0]) + 1
        ids.append(j)
        chunk = max(64, 2 * (j - start))
        start = j
    a = np.asarray(ids, dtype=np.int64)
    return np.stack([a[:-1], a[1:]], axis=1)


@dataclass(frozen=True)
class RpeResult:
    delta: float
    delta_unit: str  # "frames" or "m"
    pairs_from: str  # "est" or "gt": whose path picks the distance pairs
    pairs: np.ndarray  # [K, 2] indices into the matches
    t_ns: np.ndarray  # [K] ground-truth stamp of the pair's second pose
    trans_err_m: np.ndarray
    rot_err_rad: np.ndarray
    trans: ErrorStats
    rot: ErrorStats


DELTA_UNITS = ("frames", "m")


def rpe(pair: PosePair, delta: float, delta_unit: str = "frames", pairs_from: str = "est") -> RpeResult:
    """Relative pose error of an (already aligned) pose pair."""
    n = len(pair)
    if delta_unit == "frames":
        pairs = pairs_by_frames(n, delta)
    elif delta_unit == "m":
        if pairs_from not in ("est", "gt"):
            raise InputError(f"RPE pairs come from 'est' or 'gt', got '{pairs_from}'")
        pairs = pairs_by_distance(pair.p_est if pairs_from == "est" else pair.p_gt, float(delta))
    else:
        raise InputError(f"unknown RPE delta unit '{delta_unit}' (choose frames or m)")
    if pairs.shape[0] == 0:
        span = "matched poses" if delta_unit == "frames" else "metres of path"
        have = (
            n
            if delta_unit == "frames"
            else (float(np.linalg.norm(np.diff(pair.p_est if pairs_from == "est" else pair.p_gt, axis=0), axis=1).sum()))
        )
        raise InputError(
            f"RPE with delta {delta} {delta_unit} finds no pose pair: the trajectory has only {have:.6g} {span}; use a smaller delta"
        )
    i, j = pairs[:, 0], pairs[:, 1]
    Rg_i_T = np.transpose(pair.R_gt[i], (0, 2, 1))
    Re_i_T = np.transpose(pair.R_est[i], (0, 2, 1))
    Rq = Rg_i_T @ pair.R_gt[j]  # Q_i^-1 Q_j
    tq = (Rg_i_T @ (pair.p_gt[j] - pair.p_gt[i])[:, :, None])[:, :, 0]
    Rp = Re_i_T @ pair.R_est[j]  # P_i^-1 P_j
    tp = (Re_i_T @ (pair.p_est[j] - pair.p_est[i])[:, :, None])[:, :, 0]
    # E = Q_rel^-1 P_rel: R_E = Rq^T Rp, t_E = Rq^T (tp - tq), and ||t_E|| = ||tp - tq||.
    trans = np.linalg.norm(tp - tq, axis=1)
    rot = rotation_angle_rad(np.transpose(Rq, (0, 2, 1)) @ Rp)
    return RpeResult(float(delta), delta_unit, pairs_from, pairs, pair.t_ns[j], trans, rot, ErrorStats.of(trans), ErrorStats.of(rot))
