"""The metric core, piece by piece: association rule, alignments, pair selection, statistics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from hybrid_vio.errors import InputError
from hybrid_vio.eval.alignment import align, posyaw, umeyama
from hybrid_vio.eval.association import associate
from hybrid_vio.eval.metrics import ErrorStats, pairs_by_distance, pairs_by_frames
from hybrid_vio.trajectory import Trajectory


def _traj(t_ns, seed=0):
    rng = np.random.default_rng(seed)
    n = len(t_ns)
    return Trajectory(np.asarray(t_ns, np.int64), rng.normal(size=(n, 3)), Rotation.random(n, random_state=seed).as_quat())


def test_association_tie_goes_to_the_earlier_stamp_and_long_stamps_may_repeat():
    gt = _traj([0, 10, 20, 30, 40, 50])  # ns
    est = _traj([5, 11, 12, 45])  # 5 is 5 from both 0 and 10: evo takes 0
    pair = associate(gt, est, t_max_diff_s=6e-9)
    assert pair.i_est.tolist() == [0, 1, 2, 3]
    assert pair.i_gt.tolist() == [0, 1, 1, 4]  # gt 10 serves two estimate poses, as in evo


def test_association_agrees_with_evo_on_random_stamps():
    sync = pytest.importorskip("evo.core.sync")
    rng = np.random.default_rng(4)
    matched = 0
    for trial in range(20):
        a = np.cumsum(rng.integers(1_000_000, 60_000_000, rng.integers(50, 400)))
        b = np.cumsum(rng.integers(1_000_000, 60_000_000, rng.integers(50, 400))) + rng.integers(-(10**8), 10**8)
        offset_s = float(rng.choice([0.0, 0.013, -0.02]))
        gt, est = _traj(a + 10**9), _traj(b + 10**9)
        try:
            ours = associate(gt, est, 0.01, offset_s)
            got = sorted(zip(ours.i_gt.tolist(), ours.i_est.tolist()))
        except InputError:
            got = []
        longer = len(est) > len(gt)
        short, long_ = (gt, est) if longer else (est, gt)
        i_s, i_l = sync.matching_time_indices(short.t_ns * 1e-9, long_.t_ns * 1e-9, 0.01, offset_s if longer else -offset_s)
        want = sorted(zip(i_s, i_l) if longer else zip(i_l, i_s))
        # float seconds vs int ns can only disagree within a microsecond of the tolerance
        assert got == want or _near_boundary(gt, est, got, want, offset_s), trial
        matched += len(want)
    assert matched > 1000  # the trials do match poses, both ways round


def _near_boundary(gt, est, got, want, offset_s):
    diff = set(got) ^ set(want)
    return all(abs(abs((est.t_ns[j] + offset_s * 1e9) - gt.t_ns[i]) - 1e7) < 1e3 for i, j in diff)


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(100, 3))
    R = Rotation.from_rotvec([0.3, -1.2, 0.5]).as_matrix()
    y = 2.5 * x @ R.T + [1, 2, 3]
    R_, t_, s_ = umeyama(x, y, with_scale=True)
    np.testing.assert_allclose(R_, R, atol=1e-12)
    np.testing.assert_allclose(t_, [1, 2, 3], atol=1e-12)
    assert s_ == pytest.approx(2.5, abs=1e-12)
    with pytest.raises(InputError, match="collinear"):
        umeyama(np.outer(np.arange(10.0), [1, 1, 0]), np.outer(np.arange(10.0), [1, 0, 0]), False)


def test_posyaw_is_the_least_squares_optimum():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 3)) * [3, 2, 0.5]
    y = Rotation.from_rotvec([0.02, -0.03, 2.0]).apply(x) + [4, -1, 0.3] + rng.normal(0, 0.05, (200, 3))
    R, t = posyaw(x, y)
    cost = lambda v: ((y - (x @ Rotation.from_rotvec([0, 0, v[0]]).as_matrix().T + v[1:])) ** 2).sum()  # noqa: E731
    best = minimize(cost, np.r_[1.5, 0, 0, 0], method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000}).x
    assert np.arctan2(R[1, 0], R[0, 0]) == pytest.approx(best[0], abs=1e-6)
    np.testing.assert_allclose(t, best[1:], atol=1e-5)
    np.testing.assert_allclose(R[2], [0, 0, 1])  # only yaw


def test_alignment_needs_enough_poses():
    p = np.zeros((2, 3))
    with pytest.raises(InputError, match="'se3' needs at least 3 matched poses, got 2"):
        align(p, p, "se3")
    assert align(p[:1], p[:1], "none").s == 1.0


def test_pairs_by_frames_and_distance_follow_evo():
    filters = pytest.importorskip("evo.core.filters")
    rng = np.random.default_rng(2)
    p = np.cumsum(rng.normal(0, 0.05, (3000, 3)), axis=0)
    poses = [np.block([[np.eye(3), q[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]]) for q in p]
    for delta in (0.1, 1.0, 7.3):
        assert pairs_by_distance(p, delta).tolist() == [list(x) for x in filters.filter_pairs_by_path(poses, delta)]
    for d in (1, 7, 100):
        assert pairs_by_frames(len(p), d).tolist() == [list(x) for x in filters.filter_pairs_by_index(poses, d)]


def test_error_stats():
    s = ErrorStats.of(np.array([3.0, 4.0, 0.0, 1.0]))
    assert (s.rmse, s.mean, s.median, s.min, s.max, s.sse, s.count) == (np.sqrt(6.5), 2.0, 2.0, 0.0, 4.0, 26.0, 4)
    assert s.std == pytest.approx(np.sqrt(2.5))
