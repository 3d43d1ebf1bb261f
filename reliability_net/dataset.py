"""Training data of the learned weight: every observation's evidence and its true error.

A run with ``--set stream.features_csv=true`` writes ``features.csv`` (runtime_cpp/src/pipeline/
run_report.cpp): per observation the pixel, the undistorted normalised coordinates, the evidence
in ``EVIDENCE_FEATURES`` order and the weight in use. The simulated sequence holds the truth:
the body poses (state_groundtruth_estimate0), the camera extrinsics and a depth map per frame
(z along the optical axis). A track's seabed point is where its first observation's ray meets
the rendered depth; every later observation's true error is its measured position against the
true projection of that point, in pixels (x by fx, y by fy), in the left and, where matched, the
right camera. The first observation defines the point, so it has no error of its own and is left
out; a first pixel whose depth neighbourhood is not smooth (an animal's edge, no surface) leaves
its whole track out, since the point it tracks is ambiguous.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import Enum
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError
from reliability_net.model import EVIDENCE_FEATURES

# Depth of a track's first pixel: the 2x2 neighbours of its bilinear lookup may differ by this
# fraction at most (a surface, not an edge between the seabed and an animal).
MAX_DEPTH_SPREAD = 0.03
COLUMNS_BEFORE_EVIDENCE = ("t_ns", "track_id", "u0", "v0", "xn0_x", "xn0_y", "has_right", "xn1_x", "xn1_y")


@dataclass(frozen=True)
class Observations:
    """One row per observation (first observations and ambiguous tracks removed)."""

    evidence: np.ndarray  # float32 [N, F], raw, EVIDENCE_FEATURES order
    err2_px2: np.ndarray  # float64 [N], mean squared error per image axis, px^2
    n_axes: np.ndarray  # int64 [N], residual dimensions behind err2 (2 mono, 4 stereo)
    weight: np.ndarray  # float32 [N], the weight the run used
    t_ns: np.ndarray  # int64 [N]
    track_id: np.ndarray  # int64 [N]

    def __len__(self) -> int:
        return int(self.evidence.shape[0])

    @staticmethod
    def concatenate(parts: list[Observations]) -> Observations:
        if not parts:
            raise InputError("no observations to concatenate")
        return Observations(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Observations)))


def read_features_csv(path: Path) -> dict[str, np.ndarray]:
    """features.csv as columns; InputError naming the file if its header is not the contract's."""
    path = Path(path)
    try:
        header = path.open(encoding="utf-8").readline().strip().split(",")
    except OSError as exc:
        raise InputError(f"{path}: cannot read features.csv ({exc.strerror})") from None
    expected = [*COLUMNS_BEFORE_EVIDENCE, *EVIDENCE_FEATURES, "weight"]
    if header != expected:
        raise InputError(f"{path}: header is {header}, expected {expected} (a runtime with other evidence?)")
    data = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64, ndmin=2)
    if len(data) == 0:
        raise InputError(f"{path}: no observations (the run saw no features)")
    cols = {name: data[:, i] for i, name in enumerate(header)}
    # Stamps since 1970 in ns exceed float64's exact integers: read that column as integers.
    cols["t_ns"] = np.loadtxt(path, delimiter=",", skiprows=1, usecols=0, dtype=np.int64, ndmin=1)
    return cols


def poses_at(gt, t_ns: np.ndarray) -> np.ndarray:
    """[len(t_ns), 4, 4] T_w_b at the stamps: linear position, slerp rotation (scipy)."""
    from scipy.spatial.transform import Rotation, Slerp

    t = np.asarray(t_ns, dtype=np.int64)
    if len(gt) < 2 or t.min() < gt.t_ns[0] or t.max() > gt.t_ns[-1]:
        raise InputError(f"{gt.source}: ground truth does not cover the frames [{int(t.min())}, {int(t.max())}] ns")
    rel = (t - gt.t_ns[0]).astype(np.float64)
    t_gt = (gt.t_ns - gt.t_ns[0]).astype(np.float64)
    T = np.tile(np.eye(4), (len(t), 1, 1))
    T[:, :3, :3] = Slerp(t_gt, Rotation.from_quat(gt.q_w_xyzw))(rel).as_matrix()
    T[:, :3, 3] = np.stack([np.interp(rel, t_gt, gt.p_w[:, k]) for k in range(3)], axis=1)
    return T


def depth_at(depth_m: np.ndarray, u: float, v: float) -> float:
    """Bilinear depth at pixel (u, v) (pixel centres at integers), NaN off a smooth surface."""
    x0, y0 = int(np.floor(u)), int(np.floor(v))
    if x0 < 0 or y0 < 0 or x0 + 1 >= depth_m.shape[1] or y0 + 1 >= depth_m.shape[0]:
        return float("nan")
    q = depth_m[y0 : y0 + 2, x0 : x0 + 2].astype(np.float64)
    if not np.isfinite(q).all() or q.max() - q.min() > MAX_DEPTH_SPREAD * q.min():
        return float("nan")
    a, b = u - x0, v - y0
    return float((1 - b) * ((1 - a) * q[0, 0] + a * q[0, 1]) + b * ((1 - a) * q[1, 0] + a * q[1, 1]))


def _reprojection_px(T_w_c: np.ndarray, p_w: np.ndarray, xn: np.ndarray, fx: float, fy: float) -> np.ndarray:
    """[N, 2] measured minus true projection, pixels; NaN where the point is behind the camera."""
    R_c_w = np.transpose(T_w_c[:, :3, :3], (0, 2, 1))
    p_c = np.einsum("nij,nj->ni", R_c_w, p_w - T_w_c[:, :3, 3])
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = p_c[:, :2] / p_c[:, 2:3]
    proj[p_c[:, 2] <= 0.05] = np.nan
    return (xn - proj) * np.array([fx, fy])


class TruthKind(str, Enum):
    """Which seabed point an observation's true error is measured against."""

    RAY = "ray"  # where one earlier ray of the track meets the rendered seabed
    LANDMARK = "landmark"  # the mean of the track's seabed points over a window (the estimator's landmark)


@dataclass(frozen=True)
class Truth:
    """RAY, window_frames 0: the track's first ray (the drift since the track was born); RAY, N:
    the ray N frames earlier. LANDMARK, N: the mean of the seabed points of the track's
    observations within N frames either side (0: the whole track): what a landmark triangulated
    from those observations with true poses would be, so the error is the residual the smoother
    sees, not the drift since one chosen ray."""

    kind: TruthKind = TruthKind.RAY
    window_frames: int = 0

    def tag(self) -> str:
        """Suffix of cached observation files (empty for the first-ray truth, as before)."""
        if self.kind is TruthKind.RAY:
            return "" if self.window_frames <= 0 else f"_w{self.window_frames}"
        return f"_lm{self.window_frames}"


FIRST_RAY = Truth()  # the default truth (frozen, so one shared instance is safe)


def _track_order(ids: np.ndarray, t_ns: np.ndarray):
    """(rows sorted by track then time, start and end (exclusive) of each sorted row's track)."""
    order = np.lexsort((t_ns, ids))
    n = len(ids)
    new_track = np.ones(n, bool)
    new_track[1:] = ids[order[1:]] != ids[order[:-1]]
    start = np.maximum.accumulate(np.where(new_track, np.arange(n), 0))
    last = np.ones(n, bool)
    last[:-1] = new_track[1:]
    end = np.minimum.accumulate(np.where(last, np.arange(n) + 1, n)[::-1])[::-1]
    return order, start, end


def reference_rows(ids: np.ndarray, t_ns: np.ndarray, window_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Per observation the row whose ray defines its true point: the track's first observation
    (window_frames 0), else the track's observation window_frames earlier (the first while the
    track is younger). Returns (reference row per row, mask of first observations)."""
    order, start, _ = _track_order(ids, t_ns)
    i = np.arange(len(ids))
    pos = i - start
    back = pos if window_frames <= 0 else np.minimum(pos, window_frames)
    ref = np.empty(len(ids), dtype=np.int64)
    ref[order] = order[i - back]
    first = np.zeros(len(ids), bool)
    first[order[pos == 0]] = True
    return ref, first


def _seabed_points(cols: dict, rows: np.ndarray, seq, T_w_c0: np.ndarray) -> np.ndarray:
    """[len(rows), 3] world point where each row's own left ray meets the rendered seabed
    (NaN off a smooth surface); each frame's depth map is read once."""
    points = np.full((len(rows), 3), np.nan)
    t_rows = cols["t_ns"][rows]
    order = np.argsort(t_rows, kind="stable")
    for group in np.split(order, np.flatnonzero(np.diff(t_rows[order])) + 1):
        if len(group) == 0:
            continue
        t = int(t_rows[group[0]])
        depth = seq.depth(0, t)
        if depth is None:
            raise InputError(f"{seq.root}: no depth map for cam0 at {t} ns (simulate without --no-depth)")
        for k in group:
            row = rows[k]
            z = depth_at(depth, cols["u0"][row], cols["v0"][row])
            if np.isfinite(z):
                p_c = np.array([cols["xn0_x"][row] * z, cols["xn0_y"][row] * z, z, 1.0])
                points[k] = (T_w_c0[row] @ p_c)[:3]
    return points


def landmark_points(ids: np.ndarray, t_ns: np.ndarray, seabed_w: np.ndarray, window_frames: int) -> np.ndarray:
    """[N, 3] per observation the mean of its track's seabed points within window_frames
    observations either side (0: the whole track), NaN where fewer than two are known."""
    order, start, end = _track_order(ids, t_ns)
    n = len(ids)
    pts = seabed_w[order]
    ok = np.isfinite(pts).all(axis=1)
    csum = np.vstack([np.zeros((1, 3)), np.cumsum(np.where(ok[:, None], pts, 0.0), axis=0)])
    ccount = np.concatenate([[0], np.cumsum(ok)])
    i = np.arange(n)
    lo, hi = (start, end) if window_frames <= 0 else (np.maximum(start, i - window_frames), np.minimum(end, i + window_frames + 1))
    count = ccount[hi] - ccount[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (csum[hi] - csum[lo]) / count[:, None]
    mean[count < 2] = np.nan
    out = np.empty_like(mean)
    out[order] = mean
    return out


def _ray_points(cols: dict, ids: np.ndarray, seq, T_w_c0: np.ndarray, window_frames: int):
    """(per observation its true point from an earlier ray, mask of rows that have one)."""
    ref, first_mask = reference_rows(ids, cols["t_ns"], window_frames)
    refs = np.unique(ref[~first_mask])
    points = _seabed_points(cols, refs, seq, T_w_c0)
    p_w = np.full((len(ids), 3), np.nan)
    slot = np.full(len(ids), -1, dtype=np.int64)
    slot[refs] = np.arange(len(refs))
    has = ~first_mask
    p_w[has] = points[slot[ref[has]]]
    return p_w, has


def observations_of_run(run_dir: Path, seq_root: Path, truth: Truth = FIRST_RAY) -> Observations:
    """The observations of one run (its features.csv) against its simulated sequence's truth
    (see Truth; a ray truth leaves out the rows that define the point)."""
    from hybrid_vio.io.asl import AslSequence

    cols = read_features_csv(Path(run_dir) / "features.csv")
    seq = AslSequence(seq_root)
    gt = seq.groundtruth
    if gt is None:
        raise InputError(f"{seq_root}: no ground truth (state_groundtruth_estimate0)")
    cams = seq.rig.cameras
    T_w_b = poses_at(gt, cols["t_ns"])
    T_w_c0 = T_w_b @ cams[0].T_b_c
    ids = cols["track_id"].astype(np.int64)
    if truth.kind is TruthKind.LANDMARK:
        p_w = landmark_points(ids, cols["t_ns"], _seabed_points(cols, np.arange(len(ids)), seq, T_w_c0), truth.window_frames)
        has = np.ones(len(ids), bool)
    else:
        p_w, has = _ray_points(cols, ids, seq, T_w_c0, truth.window_frames)
    e0 = _reprojection_px(T_w_c0, p_w, np.stack([cols["xn0_x"], cols["xn0_y"]], 1), cams[0].fx, cams[0].fy)
    sq = np.sum(e0**2, axis=1)
    n_axes = np.full(len(ids), 2, dtype=np.int64)
    right = cols["has_right"] > 0.5
    if len(cams) > 1 and right.any():
        T_w_c1 = T_w_b[right] @ cams[1].T_b_c
        e1 = _reprojection_px(T_w_c1, p_w[right], np.stack([cols["xn1_x"], cols["xn1_y"]], 1)[right], cams[1].fx, cams[1].fy)
        sq[right] += np.sum(e1**2, axis=1)
        n_axes[right] = 4
    keep = has & np.isfinite(sq)
    evidence = np.stack([cols[name] for name in EVIDENCE_FEATURES], axis=1).astype(np.float32)
    return Observations(
        evidence[keep], (sq / n_axes)[keep], n_axes[keep], cols["weight"][keep].astype(np.float32), cols["t_ns"][keep], ids[keep]
    )
