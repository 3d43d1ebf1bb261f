"""Timestamp association of an estimate with a ground truth, with evo's exact rule.

evo (``sync.associate_trajectories``) walks the trajectory with FEWER poses and, for each of its
stamps, takes the nearest stamp of the other one (ties go to the earlier stamp) if it lies
within ``t_max_diff``; the estimate's stamps are shifted by ``t_offset`` for the comparison
only. A stamp of the longer trajectory may therefore be used twice, so the result is a
:class:`PosePair` of index arrays rather than two new ``Trajectory`` values (which must have
strictly increasing stamps). Here stamps are int64 ns, so the comparison is exact; evo compares
float seconds (resolution ~0.2 us at 1.4e9 s), which can only differ for a pair whose time
difference lies within a microsecond of ``t_max_diff``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_vio.conventions import s_to_ns
from hybrid_vio.errors import InputError
from hybrid_vio.trajectory import Trajectory

DEFAULT_T_MAX_DIFF_S = 0.01  # evo's default


@dataclass(frozen=True)
class PosePair:
    """Matched poses: row k pairs ground-truth pose ``i_gt[k]`` with estimate pose ``i_est[k]``."""

    t_ns: np.ndarray  # int64 [N], ground-truth stamps of the matches
    t_est_ns: np.ndarray  # int64 [N], estimate stamps (own clock, offset not applied)
    p_gt: np.ndarray  # [N, 3] m
    R_gt: np.ndarray  # [N, 3, 3]
    p_est: np.ndarray  # [N, 3] m
    R_est: np.ndarray  # [N, 3, 3]
    i_gt: np.ndarray  # int64 [N]
    i_est: np.ndarray  # int64 [N]
    t_max_diff_s: float
    t_offset_s: float

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def with_estimate(self, p_est: np.ndarray, R_est: np.ndarray) -> PosePair:
        """The same matches with transformed estimate poses (after alignment)."""
        return PosePair(
            self.t_ns, self.t_est_ns, self.p_gt, self.R_gt, p_est, R_est, self.i_gt, self.i_est, self.t_max_diff_s, self.t_offset_s
        )


def _nearest_within(short_ns: np.ndarray, long_ns: np.ndarray, max_diff_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (into short, into long) of evo's nearest-stamp matches; both arrays sorted."""
    if short_ns.size == 0 or long_ns.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    inside = (short_ns >= long_ns[0] - max_diff_ns) & (short_ns <= long_ns[-1] + max_diff_ns)
    idx = np.minimum(np.searchsorted(long_ns, short_ns, side="right"), long_ns.size - 1)
    diff_ub = long_ns[idx] - short_ns
    big = np.iinfo(np.int64).max
    diff_lb = np.where(idx > 0, short_ns - long_ns[np.maximum(idx - 1, 0)], big)
    take_ub = (diff_ub <= max_diff_ns) & (diff_ub < diff_lb)
    take_lb = ~take_ub & (diff_lb <= max_diff_ns) & (diff_lb <= diff_ub)
    keep = inside & (take_ub | take_lb)
    i_long = np.where(take_ub, idx, idx - 1)[keep]
    return np.flatnonzero(keep).astype(np.int64), i_long.astype(np.int64)


def _no_overlap_message(gt: Trajectory, est: Trajectory, t_max_diff_s: float, t_offset_s: float) -> str:
    g0, g1 = gt.t_s[0], gt.t_s[-1]
    e0, e1 = est.t_s[0] + t_offset_s, est.t_s[-1] + t_offset_s
    msg = (
        f"no matching timestamps between ground truth {gt.source} ({g0:.3f} s to {g1:.3f} s) and estimate "
        f"{est.source} ({est.t_s[0]:.3f} s to {est.t_s[-1]:.3f} s, offset {t_offset_s} s applied) "
        f"with --t-max-diff {t_max_diff_s} s"
    )
    span_g, span_e = max(g1 - g0, 1e-9), max(e1 - e0, 1e-9)
    mid_g, mid_e = 0.5 * (g0 + g1), 0.5 * (e0 + e1)
    ratio = abs(mid_e) / max(abs(mid_g), 1e-12) if mid_g else np.inf
    if 1e6 < ratio < 1e12 or 1e-12 < ratio < 1e-6 or 1e6 < span_e / span_g or span_e / span_g < 1e-6:
        msg += (
            "; the ranges differ by a factor of about 1e9: one file probably stores nanoseconds where "
            "seconds are expected (TUM files hold seconds)"
        )
    elif e1 < g0 or e0 > g1:
        gap = g0 - e0
        msg += (
            f"; the ranges do not overlap: the clocks probably differ by an offset (about {gap:.3f} s "
            f"between the starts; try --t-offset {gap:.3f})"
        )
    else:
        msg += "; the ranges overlap but no stamps are close enough: try a larger --t-max-diff"
    return msg


def associate(gt: Trajectory, est: Trajectory, t_max_diff_s: float = DEFAULT_T_MAX_DIFF_S, t_offset_s: float = 0.0) -> PosePair:
    """Match poses by time as evo does; ``t_offset_s`` is added to the estimate's stamps."""
    if not (np.isfinite(t_max_diff_s) and t_max_diff_s >= 0):
        raise InputError(f"--t-max-diff must be a finite number >= 0 s, got {t_max_diff_s}")
    if not np.isfinite(t_offset_s):
        raise InputError(f"--t-offset must be finite, got {t_offset_s}")
    if len(gt) == 0 or len(est) == 0:
        empty = gt.source if len(gt) == 0 else est.source
        raise InputError(f"{empty}: trajectory has no poses")
    max_diff_ns = int(s_to_ns(t_max_diff_s))
    offset_ns = int(s_to_ns(t_offset_s))
    est_longer = len(est) > len(gt)
    if est_longer:  # walk the ground truth, search the shifted estimate
        i_gt, i_est = _nearest_within(gt.t_ns, est.t_ns + offset_ns, max_diff_ns)
    else:  # walk the estimate, search the ground truth shifted by -offset
        i_est, i_gt = _nearest_within(est.t_ns, gt.t_ns - offset_ns, max_diff_ns)
    if i_gt.size == 0:
        raise InputError(_no_overlap_message(gt, est, t_max_diff_s, t_offset_s))
    from scipy.spatial.transform import Rotation

    R_gt = Rotation.from_quat(gt.q_w_xyzw[i_gt]).as_matrix()
    R_est = Rotation.from_quat(est.q_w_xyzw[i_est]).as_matrix()
    return PosePair(
        gt.t_ns[i_gt], est.t_ns[i_est], gt.p_w[i_gt], R_gt, est.p_w[i_est], R_est, i_gt, i_est, float(t_max_diff_s), float(t_offset_s)
    )
