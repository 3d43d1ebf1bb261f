"""Issue 17, scope 6: trajectory files as peers read them. TUM RGB-D's own fr2_desk ground truth
repeats a timestamp; evo reads it as it is and evaluates it, so `hvio eval traj` must too, with
the same figures and a warning. No download here: the fixture is written in the exact layout of
TUM's groundtruth.txt (three comment lines, 4-decimal stamps and values, mocap at 100 Hz) with
repeated stamps (different poses on the two lines, so the choice between them matters), and an
estimate whose stamps land on, just above and just below the repeats. evo is the oracle."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import evo.core.metrics as evo_metrics  # a pinned test dependency (requirements/lock.txt)
import numpy as np
import pytest
from evo.core import sync
from evo.main_ape import ape as evo_ape
from evo.main_rpe import rpe as evo_rpe
from evo.tools import file_interface

from hybrid_vio.cli.main import main
from hybrid_vio.errors import InputError
from hybrid_vio.io.trajectory_formats import read_tum

T0_S = 1311868164.3630  # the first stamp of fr2_desk's ground truth
REPEAT_ROWS = (40, 95, 150)  # rows whose stamp is written twice, the second line a nudged pose


def _pose(k: int) -> tuple[np.ndarray, np.ndarray]:
    """A desk-scale hand-held motion: metres and a slow turn, as the mocap saw it."""
    s = k / 100.0
    p = np.array([-0.13 + 0.4 * np.sin(0.7 * s), -1.11 + 0.3 * np.sin(1.1 * s + 0.4), 1.47 + 0.05 * np.cos(0.9 * s)])
    half = 0.5 * (0.3 * np.sin(0.5 * s) + 0.2)
    q = np.array([0.05 * np.sin(s), np.sin(half), 0.02 * np.cos(s), np.cos(half)])
    return p, q / np.linalg.norm(q)


def write_tum_groundtruth(path: Path, n: int = 220) -> None:
    lines = ["# ground truth trajectory", "# file: 'rgbd_dataset_freiburg2_desk.bag'", "# timestamp tx ty tz qx qy qz qw"]
    for k in range(n):
        p, q = _pose(k)
        stamp = f"{T0_S + k * 0.01:.4f}"
        lines.append(f"{stamp} " + " ".join(f"{v:.4f}" for v in (*p, *q)))
        if k in REPEAT_ROWS:  # the same stamp again, a pose 3 mm on
            lines.append(f"{stamp} " + " ".join(f"{v:.4f}" for v in (*(p + 0.003), *q)))
    path.write_text("\n".join(lines) + "\n")


def write_estimate(path: Path) -> None:
    """~30 Hz camera stamps with noise; three of them on, above and below the repeated stamps."""
    rng = np.random.default_rng(4)
    rows = list(range(2, 215, 3))
    stamps = {k: T0_S + k * 0.01 + 0.0012 for k in rows}
    stamps[REPEAT_ROWS[0] + 1] = T0_S + REPEAT_ROWS[0] * 0.01  # exactly on a repeat
    stamps[REPEAT_ROWS[1] + 1] = T0_S + REPEAT_ROWS[1] * 0.01 + 0.002  # just after one
    stamps[REPEAT_ROWS[2] + 1] = T0_S + REPEAT_ROWS[2] * 0.01 - 0.002  # just before one
    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for k in sorted(stamps):
        p, q = _pose(k)
        p = p + rng.normal(0, 0.01, 3) + 0.002 * k / 100
        lines.append(f"{stamps[k]:.6f} " + " ".join(f"{v:.6f}" for v in (*p, *q)))
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def fr2_desk_like(tmp_path):
    gt, est = tmp_path / "groundtruth.txt", tmp_path / "estimate.txt"
    write_tum_groundtruth(gt)
    write_estimate(est)
    return gt, est


def _evo_figures(gt: Path, est: Path, align: bool, scale: bool) -> dict:
    ref, e = sync.associate_trajectories(
        file_interface.read_tum_trajectory_file(str(gt)), file_interface.read_tum_trajectory_file(str(est)), max_diff=0.01
    )
    PR = evo_metrics.PoseRelation
    out = {"matched": ref.num_poses}
    out["ate"] = evo_ape(copy.deepcopy(ref), copy.deepcopy(e), PR.translation_part, align=align, correct_scale=scale).stats
    out["rpe"] = evo_rpe(
        copy.deepcopy(ref),
        copy.deepcopy(e),
        PR.translation_part,
        delta=1,
        delta_unit=evo_metrics.Unit.frames,
        align=align,
        correct_scale=scale,
        all_pairs=False,
    ).stats
    return out


def test_the_fixture_repeats_stamps_as_tum_does(fr2_desk_like):
    gt, _ = fr2_desk_like
    stamps = [line.split()[0] for line in gt.read_text().splitlines() if not line.startswith("#")]
    assert len(stamps) - len(set(stamps)) == len(REPEAT_ROWS)
    evo_traj = file_interface.read_tum_trajectory_file(str(gt))
    assert evo_traj.num_poses == 220 + len(REPEAT_ROWS)  # evo keeps every line
    assert evo_traj.check()[1]["timestamps"].startswith("wrong")  # and its own check flags them


@pytest.mark.parametrize("mode,align,scale", [("none", False, False), ("se3", True, False), ("sim3", True, True)])
def test_eval_traj_gives_evos_figures_on_a_ground_truth_with_repeated_stamps(tmp_path, fr2_desk_like, capsys, mode, align, scale):
    gt, est = fr2_desk_like
    out = tmp_path / "r.json"
    code = main(["eval", "traj", "--gt", str(gt), "--est", str(est), "--align", mode, "--rpe", "1f", "--json", str(out)])
    text = capsys.readouterr()
    assert code == 0, text.err
    r = json.loads(out.read_text())
    theirs = _evo_figures(gt, est, align, scale)
    assert r["poses"]["ground_truth"] == 223 and r["poses"]["matched"] == theirs["matched"]
    for k in ("rmse", "mean", "median", "std", "min", "max"):
        assert abs(r["ate_trans_m"][k] - theirs["ate"][k]) <= 1e-9, ("ATE", k)
        assert abs(r["rpe"][0]["trans_m"][k] - theirs["rpe"][k]) <= 1e-9, ("RPE", k)
    # row 40 is line 44 (three comment lines first); its repeat is line 45
    warning = f"{gt}: line 45: timestamp 1311868164.763000000 s repeats line 44 (3 repeated stamps in the file)"
    assert warning in r["warnings"][0] and warning in text.out and warning in text.err


def test_which_repeat_is_matched_is_evos_choice(fr2_desk_like):
    """On a repeated stamp or after it: the later line; before it: the earlier one (evo's nearest
    stamp, ties to the earlier index of the sorted search)."""
    from hybrid_vio.eval.association import associate

    gt_path, est_path = fr2_desk_like
    gt, est = read_tum(gt_path), read_tum(est_path)
    pair = associate(gt, est)
    i_ref, i_est = sync.matching_time_indices(est.t_s, gt.t_s, 0.01)
    assert pair.i_est.tolist() == i_ref and pair.i_gt.tolist() == i_est
    line_of = lambda k: k + sum(1 for r in REPEAT_ROWS if r < k)
    picked = dict(zip(pair.i_est.tolist(), pair.i_gt.tolist()))
    on, after, before = (
        int(np.argmin(np.abs(est.t_ns - round((T0_S + r * 0.01 + d) * 1e9)))) for r, d in zip(REPEAT_ROWS, (0.0, 0.002, -0.002))
    )
    assert picked[on] == line_of(REPEAT_ROWS[0]) + 1 and picked[after] == line_of(REPEAT_ROWS[1]) + 1
    assert picked[before] == line_of(REPEAT_ROWS[2])


def test_a_stamp_that_goes_back_is_still_refused(tmp_path):
    path = tmp_path / "back.txt"
    path.write_text("# t x y z qx qy qz qw\n10.0 0 0 0 0 0 0 1\n11.0 0 0 0 0 0 0 1\n10.5 0 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match=r"line 4: timestamp goes back \(11.000000000 s on line 3"):
        read_tum(path)


def test_a_utf8_byte_order_mark_is_skipped_as_evo_skips_it(tmp_path, fr2_desk_like):
    gt, _ = fr2_desk_like
    plain = "\n".join(line for line in gt.read_text().splitlines() if not line.startswith("#")) + "\n"
    bom = tmp_path / "bom.txt"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.encode())
    ours, theirs = read_tum(bom), file_interface.read_tum_trajectory_file(str(bom))
    assert len(ours) == theirs.num_poses == 223  # the first line is data, not a header to skip
    np.testing.assert_allclose(ours.t_s, theirs.timestamps, atol=1e-6)
