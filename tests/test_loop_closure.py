"""Loop closure end to end (issue 19, docs/loop_closure.md): on a short simulated circuit that
comes back to its start, the loop thread accepts loops that agree with the ground truth and the
loop-closed trajectory (trajectory_optimised.tum) beats the live, open-loop one, with candidates
found near the odometry position and by the shipped bag-of-words vocabulary alike."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from hybrid_vio.cli.main import main

LOOPS_HEADER = "t_query_ns,t_match_ns,x,y,z,qx,qy,qz,qw,inliers,score,accepted,reason"


@pytest.fixture(scope="module")
def circuit(tmp_path_factory):
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    scene = load_scene("tank_circuit")
    # A 3 x 1 m circuit at 0.3 m/s: the start comes back after about 25 s.
    small = dataclasses.replace(
        scene,
        seabed=dataclasses.replace(scene.seabed, size_m=(6.0, 4.0)),
        animals=dataclasses.replace(scene.animals, counts={"scallop": 4, "sea_urchin": 4}),
        trajectory=dataclasses.replace(scene.trajectory, speed_mps=0.3, lane_spacing_m=1.0),
    )
    root = tmp_path_factory.mktemp("loop")
    simulate(small, seed=4, out_dir=root / "seq", duration_s=36.0, render_scale=0.5, write_depth=False)
    return root / "seq"


def _ate(gt, path) -> float:
    from hybrid_vio.eval.evaluate import EvalOptions, evaluate_trajectory
    from hybrid_vio.io.trajectory_formats import read_trajectory

    est = read_trajectory(path, "tum")
    return evaluate_trajectory(gt, est, EvalOptions(align="se3", rpe_deltas=()), skip_empty_rpe=True).ate.trans.rmse


@pytest.mark.slow
@pytest.mark.parametrize("place_recognition", ["radius", "bow"])
def test_loop_closed_trajectory_beats_the_open_loop_one(circuit, tmp_path, repo_root, place_recognition):
    import sys

    sys.path.insert(0, str(repo_root / "bench"))
    from bench_loop import loop_errors

    from hybrid_vio.io.trajectory_formats import read_trajectory

    out = tmp_path / "run"
    code = main(
        [
            "run",
            "--seq",
            str(circuit),
            "--config",
            str(repo_root / "configs/runtime/tank_circuit.yaml"),
            "--out",
            str(out),
            "--no-mcap",
            "--set",
            f"loop.place_recognition={place_recognition}",
        ]
    )
    assert code == 0
    info = json.loads((out / "run.json").read_text())
    assert info["loop"]["enabled"] and info["loop"]["accepted"] >= 1, info["loop"]
    assert (out / "loops.csv").read_text().splitlines()[0] == LOOPS_HEADER
    gt = read_trajectory(circuit / "mav0" / "state_groundtruth_estimate0" / "data.csv")
    accepted = [r for r in loop_errors(gt, out / "loops.csv") if r["accepted"]]
    assert accepted and max(r["err_m"] for r in accepted) < 0.3 and max(r["err_deg"] for r in accepted) < 5.0
    live, closed = _ate(gt, out / "trajectory.tum"), _ate(gt, out / "trajectory_optimised.tum")
    print(f"{place_recognition}: ATE live {live * 1e3:.1f} mm, loop-closed {closed * 1e3:.1f} mm, {len(accepted)} loops accepted")
    assert closed < live
    assert np.isfinite(closed)
