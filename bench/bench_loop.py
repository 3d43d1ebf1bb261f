"""Loop closure on the simulator's scenes (issue 19, docs/loop_closure.md).

For every scene and seed it simulates a sequence (cached under --work/sequences, or in
--sim-cache), runs the pipeline once with loop.enabled (`hvio run`, this tree's runtime) and
prints, per run:

  ATE live      trajectory.tum, the estimator's output as published (loop closure never edits
                the smoother, so this is also the run without loop closure)
  ATE loop      trajectory_optimised.tum, every frame corrected by the final pose graph
  loops         accepted / true / false: an accepted loop is false when its measured relative
                pose is off the ground truth's by more than 0.3 m or 5 deg (issue 19)
  refused       candidates refused, by reason (run.json), and of the loops.csv rows refused how
                many were truly false / truly true against the ground truth
  recall        revisits (runs of pose-graph nodes whose true position is within 0.5 m of a true
                position at least min_age_s older, any heading: a downward camera sees the same
                floor) with at least one accepted loop, of all revisits
  loop CPU      the loop thread's CPU seconds, and per second of sequence, beside the pipeline
                thread's

--variants runs each sequence once per place recognition (loop.place_recognition).

  .venv/bin/python bench/bench_loop.py --scenes tank_circuit --seeds 1 2 3 --duration 100
  .venv/bin/python bench/bench_loop.py --scenes tank_revisit --seeds 1 --duration 60 --scale 0.5 --variants radius bow
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from hybrid_vio.jobs import RunJob, SimJob, run_job, simulate_job  # noqa: E402  (one simulate and run for every bench)

FALSE_LOOP_M, FALSE_LOOP_DEG = 0.3, 5.0  # issue 19's definition of a false loop
REVISIT_M = 0.5  # a revisit: the camera's footprint (about 1 m at the tanks' altitude) half over an old one


def ate_percent(gt, run_dir: Path, name: str) -> float:
    from hybrid_vio.eval.evaluate import EvalOptions, evaluate_trajectory
    from hybrid_vio.io.trajectory_formats import read_trajectory

    est = read_trajectory(run_dir / name, "tum")
    return evaluate_trajectory(gt, est, EvalOptions(align="se3", rpe_deltas=()), skip_empty_rpe=True).ate_percent_of_path


def gt_pose(gt, t_ns: int) -> np.ndarray:
    """T_w_b of the ground truth at t_ns (nearest sample: the simulator writes it at the IMU rate)."""
    from scipy.spatial.transform import Rotation

    i = int(np.clip(np.searchsorted(gt.t_ns, t_ns), 0, len(gt.t_ns) - 1))
    if i > 0 and abs(gt.t_ns[i - 1] - t_ns) < abs(gt.t_ns[i] - t_ns):
        i -= 1
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(gt.q_w_xyzw[i]).as_matrix()
    T[:3, 3] = gt.p_w[i]
    return T


def loop_errors(gt, loops_csv: Path) -> list[dict]:
    """Each loops.csv row with its error against the ground truth's relative pose."""
    from scipy.spatial.transform import Rotation

    rows = []
    lines = loops_csv.read_text().splitlines() if loops_csv.exists() else []
    for line in lines[1:]:
        c = line.split(",")
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat([float(x) for x in c[5:9]]).as_matrix()
        T[:3, 3] = [float(x) for x in c[2:5]]
        truth = np.linalg.inv(gt_pose(gt, int(c[0]))) @ gt_pose(gt, int(c[1]))
        E = np.linalg.inv(truth) @ T
        rows.append(
            {
                "t_query_ns": int(c[0]),
                "accepted": c[11] == "1",
                "reason": c[12],
                "inliers": int(c[9]),
                "err_m": float(np.linalg.norm(E[:3, 3])),
                "err_deg": float(np.degrees(Rotation.from_matrix(E[:3, :3]).magnitude())),
            }
        )
    return rows


def revisit_recall(gt, nodes_tum: Path, loops: list[dict], min_age_s: float) -> tuple[int, int]:
    """(revisits with an accepted loop, revisits): a revisit is a run of consecutive nodes whose
    true position is within REVISIT_M of a true position at least min_age_s older."""
    from hybrid_vio.io.trajectory_formats import read_trajectory

    t_nodes = [int(t) for t in read_trajectory(nodes_tum, "tum").t_ns] if nodes_tum.exists() else []
    revisiting = []
    for t in t_nodes:
        i = int(np.clip(np.searchsorted(gt.t_ns, t), 0, len(gt.t_ns) - 1))
        old = gt.t_ns <= t - int(min_age_s * 1e9)
        revisiting.append(bool(np.any(np.linalg.norm(gt.p_w[old] - gt.p_w[i], axis=1) <= REVISIT_M)))
    accepted_t = [r["t_query_ns"] for r in loops if r["accepted"]]
    episodes, found = 0, 0
    k = 0
    while k < len(t_nodes):
        if not revisiting[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(t_nodes) and revisiting[j + 1]:
            j += 1
        episodes += 1
        found += any(t_nodes[k] <= t <= t_nodes[j] for t in accepted_t)
        k = j + 1
    return found, episodes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["tank_circuit"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--scale", type=float, default=1.0, help="image scale of the simulation (hvio simulate --scale)")
    ap.add_argument("--variants", nargs="+", choices=["radius", "bow"], default=["radius"], help="loop.place_recognition of each run")
    ap.add_argument("--work", type=Path, default=REPO / "runs" / "bench_loop")
    ap.add_argument("--sim-cache", type=Path, default=None, help="folder of sequences <scene>_s<seed>_<duration>s[_x<scale>]")
    ap.add_argument("--reuse", action="store_true", help="keep runs of --work whose key (sequence, config, binary) is unchanged")
    ap.add_argument(
        "--set", action="append", default=[], help="extra overrides for the run, section.key=value (e.g. estimator.map_reuse=true)"
    )
    a = ap.parse_args()

    print(
        "| scene | seed | variant | ATE % live | ATE % loop | accepted | true | false | worst accepted err m / deg "
        "| refused (by reason) | refused rows false / true | recall | loop CPU s | loop CPU / s of sequence "
        "| pipeline CPU s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene in a.scenes:
        for seed in a.seeds:
            for variant in a.variants:
                print(bench_row(a, scene, seed, variant), flush=True)
    return 0


def run_overrides(a, variant: str) -> list[str]:
    """The run's --set arguments: the user's (a key without a section is a loop.* key), the
    variant's place recognition, then the bench's own (loop closure on, no census)."""
    sets = [kv if "." in kv.split("=", 1)[0] else f"loop.{kv}" for kv in a.set]
    sets += [f"loop.place_recognition={variant}", "loop.enabled=true", "census.enabled=false"]
    return [arg for kv in sets for arg in ("--set", kv)]


def bench_row(a, scene: str, seed: int, variant: str) -> str:
    from hybrid_vio.eval.suite import find_groundtruth
    from hybrid_vio.io.trajectory_formats import read_trajectory

    name = f"{scene}_s{seed}_{a.duration:g}s" + (f"_x{a.scale:g}" if a.scale != 1.0 else "")
    seq = (a.sim_cache or a.work / "sequences") / name
    simulate_job(SimJob(scene, seed, a.duration, a.scale, depth=False, out=seq))
    out = a.work / "runs" / f"{name}_{variant}"
    config = REPO / "configs" / "runtime" / f"{scene}.yaml"
    info = run_job(
        RunJob(seq, config, out, tuple(run_overrides(a, variant)), must_write=("run.json",)), fresh=not a.reuse, adopt=a.reuse
    ).run_json()
    gt = read_trajectory(find_groundtruth(seq.parent, name))
    live = ate_percent(gt, out, "trajectory.tum")
    loop = ate_percent(gt, out, "trajectory_optimised.tum")
    rows = loop_errors(gt, out / "loops.csv")
    bad = lambda r: r["err_m"] > FALSE_LOOP_M or r["err_deg"] > FALSE_LOOP_DEG  # noqa: E731
    acc = [r for r in rows if r["accepted"]]
    false = [r for r in acc if bad(r)]
    refused = [r for r in rows if not r["accepted"]]
    n_bad = sum(bad(r) for r in refused)
    worst = f"{max(r['err_m'] for r in acc):.3f} / {max(r['err_deg'] for r in acc):.2f}" if acc else "-"
    found, revisits = revisit_recall(gt, out / "keyframes_optimised.tum", rows, info["config"]["loop"]["min_age_s"])
    seg = info["loop"]["segments"][0] if info["loop"].get("segments") else {}
    seq_s = info["timing"]["sequence_s"]
    cpu = info["loop"].get("thread_cpu_s", 0.0)
    return (
        f"| {scene} | {seed} | {variant} | {live:.3f} | {loop:.3f} | {len(acc)} | {len(acc) - len(false)} | "
        f"{len(false)} | {worst} | {json.dumps(seg.get('refused', {}))} | {n_bad} / {len(refused) - n_bad} | "
        f"{found} / {revisits} | {cpu:.1f} | {cpu / seq_s if seq_s else 0:.3f} | {info['timing']['pipeline_cpu_s']:.1f} |"
    )


if __name__ == "__main__":
    sys.exit(main())
