"""Estimator benchmark on the simulator's scenes (issue 7): accuracy, speed, memory, ablations.

For every scene and seed it simulates a sequence (cached in --work), runs the C++ pipeline
once per variant, and evaluates everything with the evaluation suite (SE3 alignment, evo's
association), writing the suite table and plots under --work/report:

  handmade   the configs/runtime/<scene>.yaml as shipped (hand-made M3 weights + Huber)
  uniform    the same with estimator.weight_mode: uniform (every w = 1)
  no_huber   the same with estimator.use_huber: false
  learned    the same with estimator.weight_mode: learned (models/reliability/reliability.onnx,
             reliability_net of method.md M3, evaluated by ONNX Runtime once per frame)

and, asked for with --variants (mono scenes; stereo configs ignore the key):

  mono_prior_start  estimator.mono_init_window_s: 0 (start from the priors, v = 0)
  mono_aligned_4s   estimator.mono_init_window_s: 4 (visual-inertial alignment over 4 s)
  mono_inverse_depth  estimator.mono_landmarks: inverse_depth, factorization: cholesky (mono
                    landmarks as inverse depths in their first keyframe, prior along the ray)
  mono_inverse_depth_qr  the same with factorization: qr

and on any scene:

  map_reuse         estimator.map_reuse: true (the local map re-finds landmarks that left the
                    fixed-lag window; docs/estimator.md, "Map reuse")
  map_reuse_loose   the same with map_prior_sigma_scale: 2 (the stored covariance's sigmas doubled)
  map_reuse_r3      the same with map_search_radius_px: 3 (matches within 3 px of the prediction)

  .venv/bin/python bench/bench_estimator.py --scenes tank_survey --seeds 1 2 3 --duration 60

The whole suite (5 scenes x 3 seeds x 3 variants) is one command. Its simulate and run jobs go
through hybrid_vio/jobs (docs/evaluation.md, "Running many jobs"): --executor local (default, a
pool of --workers processes here) or ray (a one-node Ray started here, or the cluster at
--address). A sequence is kept while its key (scene, seed, duration, scale, scene file) is
unchanged; --resume keeps each run whose key (sequence, resolved config and the models it
loads, runtime binary) is unchanged, so a rerun computes only what changed and a long suite
survives an interruption; without it every run is measured again. --sim-cache reuses sequences
simulated elsewhere (named <scene>_s<seed>_<duration>s[_x<scale>]):

  nice -n 10 .venv/bin/python bench/bench_estimator.py --duration 20 --resume
  .venv/bin/python bench/bench_estimator.py --executor ray --address ray://head:10001 --workers 16 --resume

Printed per run: ATE RMSE (% of path), re-initialisations, real-time factor end to end (`hvio
run` as a user starts it, wall clock: start-up, decoding, run.mcap), of the pipeline (wall), and
of the CPU of the pipeline thread (front-end + estimator; PNG decoding runs in decode workers and
is reported apart), median and p99 frame CPU time, front-end / back-end mean, peak RSS of the run (the pipeline runs in a child
process so each run is measured alone). At the end: the suite table and a summary per scene
and variant over the seeds (mean and worst ATE %) against the issue 7 targets.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

VARIANTS = {
    "handmade": {},
    "uniform": {"weight_mode": "uniform"},
    "no_huber": {"use_huber": "false"},
    "learned": {"weight_mode": "learned"},
    # The net as a correction of the hand-made weight: w = w_handmade^(1 - s) * w_net^s.
    "learned_s0.5": {"weight_mode": "learned", "learned_share": "0.5"},
    "learned_s0.3": {"weight_mode": "learned", "learned_share": "0.3"},
    # Sensitivity: the hand-made weight with every visual sigma 10 % larger (all w / 1.21).
    "handmade_px1.1": {"pixel_sigma_px": "1.1"},
    # Mono only (stereo configs ignore the key): the start from the priors (v = 0) or after the
    # visual-inertial alignment over the first 4 s (runtime_cpp/.../mono_alignment.h).
    "mono_prior_start": {"mono_init_window_s": "0.0"},
    "mono_aligned_4s": {"mono_init_window_s": "4.0"},
    # Mono scenes: landmarks as inverse depths in their first keyframe, the prior along the ray,
    # Cholesky or QR (runtime_cpp/.../inverse_depth_factor.h; docs/estimator.md). On a stereo
    # scene only the factorization would apply.
    "mono_inverse_depth": {"mono_landmarks": "inverse_depth", "factorization": "cholesky"},
    "mono_inverse_depth_qr": {"mono_landmarks": "inverse_depth", "factorization": "qr"},
    # Map reuse: landmarks that left the window kept with their covariance and descriptor and
    # re-found (runtime_cpp/.../local_map.h; docs/estimator.md); "map_reuse_loose" takes their
    # covariance with doubled sigmas as the prior.
    "map_reuse": {"map_reuse": "true"},
    "map_reuse_loose": {"map_reuse": "true", "map_prior_sigma_scale": "2.0"},
    "map_reuse_r3": {"map_reuse": "true", "map_search_radius_px": "3.0"},
}
DEFAULT_VARIANTS = ["handmade", "uniform", "no_huber"]


# Issue 7, acceptance 2: ATE RMSE as % of path length (SE3 alignment).
TARGET_PERCENT = {
    "tank_survey": 0.3,
    "pool_repetitive": 0.5,
    "harbor_turbid": 1.0,
    "agile_blur": 2.0,
    "blackout": 2.0,
    "harbor_aqualoc": 1.0,
}


def variant_config(scene: str, variant: str, out_dir: Path) -> Path:
    """The scene's shipped config with the variant's estimator keys on top (an overlay)."""
    lines = [f"base: {REPO / 'configs' / 'runtime' / f'{scene}.yaml'}", "estimator:"]
    lines += [f"  {key}: {value}" for key, value in VARIANTS[variant].items()]
    path = out_dir / f"{scene}_{variant}.yaml"
    path.write_text("\n".join(lines if VARIANTS[variant] else lines[:1]) + "\n")
    return path


def ate_percent(run_dir: Path, seq_root: Path, name: str) -> float:
    """ATE RMSE in % of path for one run, by the evaluation suite's readers and rules."""
    from hybrid_vio.errors import InputError
    from hybrid_vio.eval.evaluate import EvalOptions, evaluate_trajectory
    from hybrid_vio.eval.suite import find_groundtruth
    from hybrid_vio.io.trajectory_formats import read_trajectory

    try:
        gt = read_trajectory(find_groundtruth(seq_root, name))
        est = read_trajectory(run_dir / "trajectory.tum", "tum")
        return evaluate_trajectory(gt, est, EvalOptions(align="se3", rpe_deltas=()), skip_empty_rpe=True).ate_percent_of_path
    except (InputError, OSError, ValueError):
        return float("nan")


def run_figures(res) -> dict:
    """The bench's figures of one `hvio run` (a RunResult of hybrid_vio.jobs: the child process
    as a user starts it, start-up, decoding and run.mcap included, timed by wall clock; its
    peak RSS and CPU its own)."""
    info_path = Path(res.out) / "run.json"
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    if res.exit_code not in (0, 5) or "timing" not in info:
        return {"failed": res.stderr_tail.strip().splitlines()[-1] if res.stderr_tail.strip() else f"exit {res.exit_code}"}
    seq_s = info["timing"]["sequence_s"]
    return {
        "timing": info["timing"],
        "counts": info["counts"],
        "failures": info["failures"],
        "status": info["status"],
        "process_cpu_s": res.cpu_s,
        "realtime_factor_cpu": info["timing"]["realtime_factor_cpu"],
        "end_to_end_wall_s": res.wall_s,
        "realtime_factor_end_to_end": seq_s / res.wall_s if res.wall_s > 0 else 0.0,
        "peak_rss_mb": res.peak_rss_mb,
        "cached": res.from_cache,
    }


def stage_means_ms(out: Path) -> dict:
    """Mean front-end and back-end milliseconds per frame from timing.csv (the medians hide the
    back-end, which works on keyframes only)."""
    fe, be = [], []
    try:
        lines = (out / "timing.csv").read_text().splitlines()
        header = lines[0].split(",")
        # CPU time of the pipeline thread where timing.csv has it (load-independent), else wall.
        i_fe, i_be = (
            (header.index("frontend_cpu_ms"), header.index("backend_cpu_ms"))
            if "frontend_cpu_ms" in header
            else (header.index("frontend_ms"), header.index("backend_ms"))
        )
        for line in lines[1:]:
            cells = line.split(",")
            fe.append(float(cells[i_fe]))
            be.append(float(cells[i_be]))
    except (OSError, ValueError, IndexError):
        return {}
    n = max(len(fe), 1)
    return {"frontend_ms_mean": sum(fe) / n, "backend_ms_mean": sum(be) / n}


def summary_lines(rows: list[dict]) -> list[str]:
    lines = [
        "| scene | variant | seeds | ATE % mean | ATE % worst | target % | met | re-inits | rt x end-to-end "
        "(hvio run, wall, slowest / median) | rt x pipeline wall (median) "
        "| rt x CPU (pipeline thread) | frame CPU ms median | p99 | front-end CPU ms mean | back-end CPU ms mean "
        "| decode CPU s | peak RSS MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    keys = sorted({(r["scene"], r["variant"]) for r in rows}, key=lambda k: (k[0], list(VARIANTS).index(k[1])))
    for scene, variant in keys:
        cell = [r for r in rows if r["scene"] == scene and r["variant"] == variant]
        ate = [r.get("ate_percent", float("nan")) for r in cell]
        ok = [x for x in ate if x == x]
        worst = max(ok) if len(ok) == len(ate) and ok else float("nan")
        target = TARGET_PERCENT.get(scene, float("nan"))
        t = [r.get("timing", {}) for r in cell]
        med = lambda k, t=t: statistics.median([x.get(k, 0.0) for x in t]) if t else 0.0
        e2e = [r.get("realtime_factor_end_to_end", 0.0) for r in cell]
        e2e_min, e2e_med = min(e2e), statistics.median(e2e)
        lines.append(
            f"| {scene} | {variant} | {len(cell)} | {statistics.mean(ok) if ok else float('nan'):.3f} | {worst:.3f} | "
            f"{target} | {'yes' if worst <= target else 'NO'} | "
            f"{sum(r.get('counts', {}).get('reinitialisations', 0) for r in cell)} | {e2e_min:.2f} / {e2e_med:.2f} | "
            f"{med('realtime_factor'):.2f} | "
            f"{statistics.median([r.get('realtime_factor_cpu', 0.0) for r in cell]):.2f} | "
            f"{med('total_cpu_ms_median'):.1f} | {med('total_cpu_ms_p99'):.1f} | "
            f"{statistics.mean([r.get('frontend_ms_mean', 0.0) for r in cell]):.1f} | "
            f"{statistics.mean([r.get('backend_ms_mean', 0.0) for r in cell]):.2f} | {med('decode_cpu_s'):.1f} | "
            f"{max(r.get('peak_rss_mb', 0) for r in cell):.0f} |"
        )
    return lines


def parse_args() -> argparse.Namespace:
    from hybrid_vio.jobs import add_executor_args

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # harbor_aqualoc (a real ROV's path from the shared data, a long dive) is asked for by name
    ap.add_argument("--scenes", nargs="+", default=[s for s in TARGET_PERCENT if s != "harbor_aqualoc"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument(
        "--duration",
        type=float,
        default=60.0,
        help="seconds per sequence (the scenes' full runs are a few minutes: pass e.g. 300 to use them whole)",
    )
    ap.add_argument("--scale", type=float, default=1.0, help="image scale of the simulation")
    ap.add_argument("--variants", nargs="+", default=DEFAULT_VARIANTS, choices=list(VARIANTS))
    ap.add_argument("--work", type=Path, default=REPO / "runs" / "bench_estimator")
    ap.add_argument(
        "--resume", action="store_true", help="keep runs of --work whose key (sequence, config, binary) is unchanged (the job cache)"
    )
    ap.add_argument(
        "--sim-cache",
        type=Path,
        default=None,
        help="folder of simulated sequences <scene>_s<seed>_<duration>s[_x<scale>], filled and reused",
    )
    # One run at a time by default: each run's speed and memory are measured, and runs side by
    # side share the cores.
    add_executor_args(ap, default_workers=1)
    return ap.parse_args()


def sim_jobs(a: argparse.Namespace, seq_root: Path) -> list:
    """One simulate job per scene and seed, into --sim-cache or the work folder."""
    from hybrid_vio.jobs import SimJob

    jobs = []
    for scene in a.scenes:
        for seed in a.seeds:
            name = f"{scene}_s{seed}"
            cached = a.sim_cache / (f"{name}_{a.duration:g}s" + (f"_x{a.scale:g}" if a.scale != 1.0 else "")) if a.sim_cache else None
            jobs.append(SimJob(scene, seed, a.duration, a.scale, depth=False, out=cached or seq_root / name))
    return jobs


def print_row(name: str, variant: str, scene: str, r: dict) -> None:
    t = r.get("timing", {})
    print(
        f"[bench] {name:22s} {variant:9s} ATE {r.get('ate_percent', float('nan')):7.3f} % "
        f"(target {TARGET_PERCENT.get(scene, float('nan'))})  re-inits "
        f"{r.get('counts', {}).get('reinitialisations', '-')}  end-to-end x{r.get('realtime_factor_end_to_end', 0):5.2f} "
        f"rt x{t.get('realtime_factor', 0):5.2f} "
        f"(CPU x{t.get('realtime_factor_cpu', 0):5.2f})  frame CPU ms median "
        f"{t.get('total_cpu_ms_median', 0):6.1f} p99 {t.get('total_cpu_ms_p99', 0):6.1f} "
        f"(mean front {r.get('frontend_ms_mean', 0):5.1f} back {r.get('backend_ms_mean', 0):5.2f})  "
        f"peak RSS {r.get('peak_rss_mb', 0):6.0f} MB  divergences "
        f"{r.get('failures', {}).get('divergences', '-')}  {'(cached) ' if r.get('cached') else ''}{r.get('failed', '')}",
        flush=True,
    )


def run_suite(a: argparse.Namespace, executor, seq_root: Path, run_root: Path, cfg_dir: Path) -> list[dict]:
    """Every sequence simulated (or kept), then every (sequence, variant) run (or kept, with
    --resume) on ``executor``; the rows of the runs, in order."""
    import functools

    from hybrid_vio.jobs import RunJob, run_job, simulate_job

    for job, sim in executor.map(simulate_job, sim_jobs(a, seq_root)):
        seq = seq_root / f"{job.scene}_s{job.seed}"
        if job.out != seq and not seq.exists():
            seq.symlink_to(job.out.resolve(), target_is_directory=True)
        how = "kept" if sim.from_cache else "adopted" if sim.adopted else f"simulated in {sim.wall_s:.0f} s"
        print(f"[bench] sequence {seq.name}: {sim.frames} frames, {how}", flush=True)
    labels = [(scene, seed, variant) for scene in a.scenes for seed in a.seeds for variant in a.variants]
    runs = [
        RunJob(seq_root / f"{sc}_s{se}", variant_config(sc, v, cfg_dir), run_root / v / f"{sc}_s{se}" / "run_0", mcap=True)
        for sc, se, v in labels
    ]
    rows = []
    results = executor.map(functools.partial(run_job, fresh=not a.resume), runs)
    for (job, res), (scene, seed, variant) in zip(results, labels):
        r = run_figures(res)
        name = f"{scene}_s{seed}"
        r["ate_percent"] = ate_percent(job.out, seq_root, name) if "failed" not in r else float("nan")
        r.update(stage_means_ms(job.out))
        r.update(scene=scene, seed=seed, variant=variant)
        rows.append(r)
        print_row(name, variant, scene, r)
    return rows


def main() -> int:
    a = parse_args()
    from hybrid_vio.eval.evaluate import EvalOptions, RpeDelta
    from hybrid_vio.eval.report import suite_markdown, suite_rows, write_text_atomic
    from hybrid_vio.eval.suite import evaluate_suite
    from hybrid_vio.jobs import make_executor

    seq_root, run_root, cfg_dir = a.work / "sequences", a.work / "runs", a.work / "configs"
    cfg_dir.mkdir(parents=True, exist_ok=True)
    seq_root.mkdir(parents=True, exist_ok=True)
    with make_executor(a.executor, a.workers, a.address) as executor:
        rows = run_suite(a, executor, seq_root, run_root, cfg_dir)
    options = EvalOptions(align="se3", rpe_deltas=(RpeDelta(1, "m"),))
    res = evaluate_suite(run_root, seq_root, options)
    table = suite_rows(res)
    report = a.work / "report"
    report.mkdir(exist_ok=True)
    summary = "\n".join(summary_lines(rows)) + "\n"
    write_text_atomic(report / "suite.md", suite_markdown(res, table) + "\n## Against issue 7's targets\n\n" + summary)
    write_text_atomic(report / "runs.json", json.dumps(rows, indent=2))
    print(suite_markdown(res, table))
    print(summary)
    print(f"[bench] report: {report}/suite.md, per-run figures in {report}/runs.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
