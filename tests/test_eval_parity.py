"""Acceptance 1: ATE and RPE agree with evo (the test oracle; never imported by the package) to
1e-6 m / 1e-6 rad on simulated pairs with noise, drift, scale error and time offset, for every
alignment both tools have (none, SE3, Sim3) and RPE by frames and by metres."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import evo.core.metrics as evo_metrics  # noqa: E402  (a pinned dependency: requirements/lock.txt)
import numpy as np
import pytest
from evo.core import sync  # noqa: E402
from evo.core.trajectory import PoseTrajectory3D  # noqa: E402
from evo.main_ape import ape as evo_ape  # noqa: E402
from evo.main_rpe import rpe as evo_rpe  # noqa: E402

from hybrid_vio.eval.evaluate import EvalOptions, RpeDelta, evaluate_trajectory
from hybrid_vio.eval.perturb import Perturbation, lissajous, perturb
from hybrid_vio.io.trajectory_formats import write_tum

TOL = 1e-6
STATS = ("rmse", "mean", "median", "std", "min", "max")
EVO_ALIGN = {"none": (False, False), "se3": (True, False), "sim3": (True, True)}
DELTAS = (RpeDelta(1, "frames"), RpeDelta(10, "frames"), RpeDelta(0.5, "m"), RpeDelta(2.0, "m"))


def _pairs():
    """(name, gt, est, t_offset_s). Stamp jitter stays below 4 ms against t_max_diff 10 ms, so no
    match lies near the tolerance where evo's float seconds and our int ns could disagree."""
    gt = lissajous(800, 20.0, seed=1, source="gt")
    dense_gt = lissajous(3000, 100.0, seed=2, source="gt100")
    return [
        ("noise", gt, perturb(gt, Perturbation(position_noise_m=0.05, rotation_noise_rad=0.01, seed=3)), 0.0),
        (
            "drift",
            gt,
            perturb(
                gt,
                Perturbation(
                    drift_m_per_s=(0.01, -0.004, 0.002),
                    yaw_drift_rad_per_s=0.002,
                    position_noise_m=0.01,
                    rotvec_rad=(0.0, 0.0, 0.8),
                    translation_m=(2.0, -1.0, 0.3),
                    seed=4,
                ),
            ),
            0.0,
        ),
        (
            "scale",
            gt,
            perturb(
                gt,
                Perturbation(
                    scale=1.37,
                    rotvec_rad=(0.2, -0.1, 1.9),
                    translation_m=(5, 1, -2),
                    position_noise_m=0.02,
                    body_rotvec_rad=(0.02, 0.0, -0.03),
                    seed=5,
                ),
            ),
            0.0,
        ),
        (
            "time_offset",
            gt,
            perturb(
                gt,
                Perturbation(
                    time_offset_s=0.25, stamp_jitter_s=0.004, keep_fraction=0.7, position_noise_m=0.03, rotation_noise_rad=0.005, seed=6
                ),
            ),
            -0.25,
        ),
        # the estimate is the longer trajectory here: evo walks the ground truth instead
        (
            "dense_est",
            lissajous(240, 8.0, seed=2, source="gt8"),
            perturb(
                dense_gt,
                Perturbation(
                    scale=0.8, drift_m_per_s=(0.0, 0.02, 0.0), position_noise_m=0.02, stamp_jitter_s=0.001, time_offset_s=0.1, seed=7
                ),
            ),
            -0.1,
        ),
    ]


PAIRS = _pairs()


def _evo_traj(tr):
    return PoseTrajectory3D(tr.p_w.copy(), np.roll(tr.q_w_xyzw, 1, axis=1), tr.t_s, name=tr.source)


def _assert_stats(ours, theirs: dict, what: str):
    for k in STATS:
        assert abs(getattr(ours, k) - theirs[k]) <= TOL, f"{what} {k}: ours {getattr(ours, k)} evo {theirs[k]}"


@pytest.mark.parametrize("name,gt,est,offset", PAIRS, ids=[p[0] for p in PAIRS])
@pytest.mark.parametrize("mode", ["none", "se3", "sim3"])
def test_ate_and_rpe_match_evo_python_api(name, gt, est, offset, mode):
    ref_s, est_s = sync.associate_trajectories(_evo_traj(gt), _evo_traj(est), max_diff=0.01, offset_2=offset)
    ours = evaluate_trajectory(gt, est, EvalOptions(align=mode, t_offset_s=offset, rpe_deltas=DELTAS))
    assert len(ours.pair) == ref_s.num_poses
    np.testing.assert_array_equal(ours.pair.t_est_ns * 1e-9, est.t_s[ours.pair.i_est])
    np.testing.assert_allclose(ours.pair.t_ns * 1e-9, ref_s.timestamps, atol=1e-6)
    al, cs = EVO_ALIGN[mode]
    PR = evo_metrics.PoseRelation
    for rel, stats in ((PR.translation_part, ours.ate.trans), (PR.rotation_angle_rad, ours.ate.rot)):
        res = evo_ape(copy.deepcopy(ref_s), copy.deepcopy(est_s), rel, align=al, correct_scale=cs)
        _assert_stats(stats, res.stats, f"{name}/{mode} ATE {rel.value}")
        if rel is PR.translation_part:
            np.testing.assert_allclose(ours.ate.trans_err_m, res.np_arrays["error_array"], atol=TOL)
    for d, r in zip(DELTAS, ours.rpe):
        unit = evo_metrics.Unit.frames if d.unit == "frames" else evo_metrics.Unit.meters
        for rel, stats in ((PR.translation_part, r.trans), (PR.rotation_angle_rad, r.rot)):
            res = evo_rpe(copy.deepcopy(ref_s), copy.deepcopy(est_s), rel, delta=d.value, delta_unit=unit, align=al, correct_scale=cs)
            assert stats.count == res.np_arrays["error_array"].size, f"{name}/{mode} RPE {d.label()} pair count"
            _assert_stats(stats, res.stats, f"{name}/{mode} RPE {d.label()} {rel.value}")


@pytest.mark.parametrize("mode", ["se3", "sim3"])
def test_align_on_first_matches_follows_evo_n_to_align(mode):
    _, gt, est, offset = next(p for p in PAIRS if p[0] == "drift")
    ref_s, est_s = sync.associate_trajectories(_evo_traj(gt), _evo_traj(est), max_diff=0.01, offset_2=offset)
    ours = evaluate_trajectory(gt, est, EvalOptions(align=mode, align_first=60, rpe_deltas=()))
    al, cs = EVO_ALIGN[mode]
    res = evo_ape(ref_s, est_s, evo_metrics.PoseRelation.translation_part, align=al, correct_scale=cs, n_to_align=60)
    _assert_stats(ours.ate.trans, res.stats, f"{mode} aligned on 60")
    full = evaluate_trajectory(gt, est, EvalOptions(align=mode, rpe_deltas=()))
    assert ours.ate.trans.rmse > full.ate.trans.rmse + 1e-3  # it did align on fewer poses


def test_pairs_cover_the_required_perturbations():
    # acceptance 1 asks for >= 5 pairs with noise, drift, scale error and time offset
    assert len(PAIRS) >= 5
    assert {"noise", "drift", "scale", "time_offset"} <= {p[0] for p in PAIRS}


def _evo_cli(tool: str, args: list[str], home: Path) -> dict:
    exe = Path(sys.executable).with_name(tool)
    assert exe.exists(), f"{exe} missing: evo is a pinned dependency (requirements/lock.txt)"
    out = home / f"{tool}_{abs(hash(tuple(args)))}.zip"
    env = {**os.environ, "HOME": str(home), "MPLBACKEND": "Agg"}
    subprocess.run([str(exe), *args, "--save_results", str(out), "--no_warnings"], check=True, env=env, capture_output=True, text=True)
    with zipfile.ZipFile(out) as z:
        return json.loads(z.read("stats.json"))


@pytest.fixture(scope="module")
def evo_home(tmp_path_factory):
    return tmp_path_factory.mktemp("evo_home")  # evo writes ~/.evo/settings.json on first use


# (pair, alignment, runs): Sim(3) on the scale pair, SE(3) on the offset pair (the executables
# cost ~2 s each, so not the full matrix, which the Python API test above covers)
CLI_CASES = [("scale", "sim3", ("ape_t", "ape_r", "rpe_m", "rpe_fr")), ("time_offset", "se3", ("ape_t", "rpe_m"))]


@pytest.mark.slow
@pytest.mark.parametrize("name,mode,runs", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_hvio_matches_evo_executables_on_files(tmp_path, evo_home, name, mode, runs, capsys):
    """The whole path, files included: our TUM writer, our reader and `hvio eval traj` against
    `evo_ape` / `evo_rpe` reading the same files."""
    from hybrid_vio.cli.main import main

    _, gt, est, offset = next(p for p in PAIRS if p[0] == name)
    g, e = tmp_path / "gt.tum", tmp_path / "est.tum"
    write_tum(g, gt)
    write_tum(e, est)
    js = tmp_path / "ours.json"
    assert (
        main(
            [
                "eval",
                "traj",
                "--gt",
                str(g),
                "--est",
                str(e),
                "--align",
                mode,
                "--t-offset",
                str(offset),
                "--rpe",
                "1f",
                "--rpe",
                "1m",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    ours = json.loads(js.read_text())
    flags = {"se3": ["-a"], "sim3": ["-a", "-s"]}[mode]
    common = [str(g), str(e), *flags, "--t_offset", str(offset), "--t_max_diff", "0.01"]
    calls = {
        "ape_t": ("evo_ape", [], ours["ate_trans_m"]),
        "ape_r": ("evo_ape", ["-r", "angle_rad"], ours["ate_rot_rad"]),
        "rpe_m": ("evo_rpe", ["-d", "1", "-u", "m"], ours["rpe"][1]["trans_m"]),
        "rpe_fr": ("evo_rpe", ["-d", "1", "-u", "f", "-r", "angle_rad"], ours["rpe"][0]["rot_rad"]),
    }
    for run in runs:
        tool, extra, mine = calls[run]
        theirs = _evo_cli(tool, ["tum", *common, *extra], evo_home)
        for k in STATS:
            assert abs(mine[k] - theirs[k]) <= TOL, f"{run} {k}: ours {mine[k]} {tool} {theirs[k]}"
    capsys.readouterr()
