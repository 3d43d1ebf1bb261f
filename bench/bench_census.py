"""The biological census on the simulator's scenes (issue 21, docs/census.md).

For every scene and seed it simulates a sequence (cached in --sim-cache), then runs the pipeline
(`hvio run`, this tree's runtime, the scene's runtime config with census on) in up to four ways
and scores each with `hvio eval census` against the animals the camera saw:

  detector   the shipped detector on keyframes
  oracle     the simulator's true boxes (--oracle-boxes): mapping errors only
  oracle-M6off   the same with census.deform_on_loop=false: the double counts M6 removes
  off        census.enabled=false: the baseline of the CPU overhead

and prints one row per run: per species true / counted / double counts / misses / false
positives, count error %, position RMSE, density-centre offset; the census thread's CPU seconds
against the pipeline thread's (overhead = the census run's pipeline + census CPU over the
census-off run's pipeline CPU; share = the census thread's part of the run's thread CPU:
pipeline, image decoding, loop closure and census) and resident memory per minute of sequence
time (run.json `timing.rss_mb_per_minute`).

  .venv/bin/python bench/bench_census.py --scenes tank_survey tank_revisit --seeds 1 2 3 --duration 40
  .venv/bin/python bench/bench_census.py --scenes tank_survey --seeds 1 --duration 600 --scale 0.5 --modes oracle detector off
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from hybrid_vio.jobs import RunJob, SimJob, run_job, simulate_job  # noqa: E402  (one simulate and run for every bench)

MODES = {
    "detector": [],
    "oracle": ["--oracle-boxes"],
    "oracle-M6off": ["--oracle-boxes", "--set", "census.deform_on_loop=false"],
    "off": ["--set", "census.enabled=false"],
}


SHORT = {"sea_cucumber": "cuc", "sea_urchin": "urc", "scallop": "sca"}


def census_share_pct(info: dict) -> float:
    """The census thread's CPU over all the run's threads' (pipeline, decoding, loop, census)."""
    t = info["timing"]
    census_cpu = info.get("census", {}).get("thread_cpu_s", 0.0)
    total = t["pipeline_cpu_s"] + t.get("decode_cpu_s", 0.0) + info.get("loop", {}).get("thread_cpu_s", 0.0) + census_cpu
    return 100 * census_cpu / total if total > 0 else 0.0


def row(scene: str, seed: int, mode: str, info: dict, rep: dict | None, off_cpu_s: float | None) -> str:
    t = info["timing"]
    census_cpu = info.get("census", {}).get("thread_cpu_s", 0.0)
    base = off_cpu_s if off_cpu_s else t["pipeline_cpu_s"]
    over = f"{100 * (census_cpu + t['pipeline_cpu_s'] - base) / base:.1f}" if off_cpu_s else "-"
    rss = "/".join(f"{v:.0f}" for v in t.get("rss_mb_per_minute", []))
    cpu = f"{t['pipeline_cpu_s']:.1f} | {census_cpu:.1f} | {census_share_pct(info):.1f} | {over}"
    if rep is None:
        return f"| {scene} | {seed} | {mode} | - | - | - | - | - | - | {cpu} | {rss} |"
    sp = " ".join(
        f"{SHORT.get(n, n[:3])} " + "/".join(str(s[k]) for k in ("true", "counted", "double_counts", "misses", "false_positives"))
        for n, s in rep["species"].items()
    )
    errs = " ".join(f"{s['count_error_pct']:+.0f}" if s["count_error_pct"] is not None else "-" for s in rep["species"].values())
    rmse = f"{rep['position_rmse_m']:.3f}" if rep["position_rmse_m"] is not None else "-"
    off = f"{rep['density_centre_offset_m']:.2f}" if rep["density_centre_offset_m"] is not None else "-"
    return (
        f"| {scene} | {seed} | {mode} | {sp} | {errs} | {rep['double_counts']} | {rmse} | {off} | "
        f"{info.get('loop', {}).get('accepted', 0)} | {cpu} | {rss} |"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["tank_survey", "tank_revisit"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3, 4, 5, 6, 51, 52, 53])
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--scale", type=float, default=1.0, help="simulator image scale (0.5: a quarter of the pixels)")
    ap.add_argument("--modes", nargs="+", choices=tuple(MODES), default=list(MODES))
    ap.add_argument("--work", type=Path, default=REPO / "runs" / "bench_census")
    ap.add_argument("--sim-cache", type=Path, default=None, help="folder of sequences <scene>_s<seed>_<duration>s")
    ap.add_argument("--reuse", action="store_true", help="keep runs of --work whose key (sequence, config, binary) is unchanged")
    a = ap.parse_args()

    from hybrid_vio.census.evaluate import evaluate_census

    print("species: true/counted/double/misses/false+ (cuc = sea_cucumber, urc = sea_urchin, sca = scallop)")
    print(
        "| scene | seed | census | per species t/c/d/m/f | count error % | double counts | position RMSE m "
        "| density-centre offset m | loops | pipeline CPU s | census CPU s | census share % | overhead % "
        "| RSS MB per minute |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene in a.scenes:
        for seed in a.seeds:
            name = f"{scene}_s{seed}_{a.duration:g}s" + (f"_x{a.scale:g}" if a.scale != 1 else "")
            seq = (a.sim_cache or a.work / "sequences") / name
            simulate_job(SimJob(scene, seed, a.duration, a.scale, depth=False, out=seq))
            config = REPO / "configs" / "runtime" / f"{scene}.yaml"
            jobs = {m: RunJob(seq, config, a.work / "runs" / f"{name}_{m}", tuple(MODES[m]), must_write=("run.json",)) for m in a.modes}
            infos = {m: run_job(job, fresh=not a.reuse, adopt=a.reuse).run_json() for m, job in jobs.items()}
            off_cpu = infos["off"]["timing"]["pipeline_cpu_s"] if "off" in infos else None
            for m, info in infos.items():
                rep = None if m == "off" else evaluate_census(a.work / "runs" / f"{name}_{m}", seq)
                print(row(scene, seed, m, info, rep, off_cpu), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
