"""Estimator benchmark on the simulator's scenes (issue 7): accuracy, speed, memory, ablations.

For every scene and seed it simulates a sequence (cached in --work), runs the C++ pipeline
once per variant, and evaluates everything with the evaluation suite (SE3 alignment, evo's
association), writing the suite table and plots under --work/report:

  handmade   the configs/runtime/<scene>.yaml as shipped (hand-made M3 weights + Huber)
  uniform    the same with estimator.weight_mode: uniform (every w = 1)
  no_huber   the same with estimator.use_huber: false

  .venv/bin/python bench/bench_estimator.py --scenes tank_survey --seeds 1 2 3 --duration 60

Printed per run: ATE RMSE (m, % of path), real-time factor, median and p99 frame latency,
peak RSS of the run (the pipeline runs in a child process so each run is measured alone).
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

VARIANTS = {
    "handmade": {},
    "uniform": {"weight_mode": "uniform"},
    "no_huber": {"use_huber": "false"},
}


def variant_config(scene: str, variant: str, out_dir: Path) -> Path:
    text = (REPO / "configs" / "runtime" / f"{scene}.yaml").read_text()
    head, est = text.split("\nestimator:", 1)
    for key, value in VARIANTS[variant].items():
        est, n = re.subn(rf"^(\s+{key}: )\S+", rf"\g<1>{value}", est, count=1, flags=re.M)
        if n != 1:
            raise SystemExit(f"configs/runtime/{scene}.yaml: estimator.{key} not found")
    path = out_dir / f"{scene}_{variant}.yaml"
    path.write_text(head + "\nestimator:" + est)
    return path


def simulate(scene: str, seed: int, duration: float, scale: float, out: Path) -> None:
    if (out / "mav0" / "state_groundtruth_estimate0" / "data.csv").exists():
        return
    cmd = [sys.executable, "-m", "hybrid_vio.cli.main", "simulate", "--scene", scene, "--seed", str(seed),
           "--duration", str(duration), "--scale", str(scale), "--no-depth", "--out", str(out), "--overwrite"]
    print("[bench] simulating:", " ".join(cmd[3:]), flush=True)
    subprocess.run(cmd, check=True, cwd=REPO)


def run_pipeline(seq: Path, config: Path, out: Path) -> dict:
    """One run in a child process: its peak RSS is its own."""
    code = ("import json, resource, sys; from hybrid_vio.runtime import native; "
            "s = native.run_sequence(sys.argv[1], sys.argv[2], sys.argv[3]); "
            "print(json.dumps({'timing': s['timing'], 'counts': s['counts'], 'failures': s['failures'],"
            " 'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))")
    proc = subprocess.run([sys.executable, "-c", code, str(seq), str(config), str(out)], capture_output=True,
                          text=True, cwd=REPO)
    if proc.returncode != 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "run.json").write_text(json.dumps({"status": "failed", "error": proc.stderr[-2000:]}))
        return {"failed": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["tank_survey", "pool_repetitive", "harbor_turbid", "agile_blur",
                                                     "blackout"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per sequence (the scenes' full runs are "
                                                                 "a few minutes: pass e.g. 300 to use them whole)")
    ap.add_argument("--scale", type=float, default=1.0, help="image scale of the simulation")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--work", type=Path, default=REPO / "runs" / "bench_estimator")
    a = ap.parse_args()

    from hybrid_vio.eval.evaluate import EvalOptions, RpeDelta
    from hybrid_vio.eval.report import suite_markdown, suite_rows, write_text_atomic
    from hybrid_vio.eval.suite import evaluate_suite

    seq_root, run_root, cfg_dir = a.work / "sequences", a.work / "runs", a.work / "configs"
    cfg_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for scene in a.scenes:
        for seed in a.seeds:
            name = f"{scene}_s{seed}"
            seq = seq_root / name
            simulate(scene, seed, a.duration, a.scale, seq)
            for variant in a.variants:
                out = run_root / variant / name / "run_0"
                r = run_pipeline(seq, variant_config(scene, variant, cfg_dir), out)
                r.update(scene=scene, seed=seed, variant=variant)
                rows.append(r)
                t = r.get("timing", {})
                print(f"[bench] {name:22s} {variant:9s} rt x{t.get('realtime_factor', 0):5.2f}  "
                      f"frame ms median {t.get('total_ms_median', 0):6.1f} p99 {t.get('total_ms_p99', 0):6.1f}  "
                      f"peak RSS {r.get('peak_rss_mb', 0):6.0f} MB  divergences "
                      f"{r.get('failures', {}).get('divergences', '-')}  {r.get('failed', '')}", flush=True)
    options = EvalOptions(align="se3", rpe_deltas=(RpeDelta(1, "m"),))
    res = evaluate_suite(run_root, seq_root, options)
    table = suite_rows(res)
    report = a.work / "report"
    report.mkdir(exist_ok=True)
    write_text_atomic(report / "suite.md", suite_markdown(res, table))
    (report / "runs.json").write_text(json.dumps(rows, indent=2))
    print(suite_markdown(res, table))
    print(f"[bench] report: {report}/suite.md, per-run figures in {report}/runs.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
