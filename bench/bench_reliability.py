"""Speed of the learned reliability weight in the C++ runtime (issue 18: <= 0.5 ms per frame for
200 features on one core): frontend::LearnedWeight, one ONNX Runtime call per frame on all its
observations, exactly as the pipeline calls it.

  .venv/bin/python bench/bench_reliability.py [--model models/reliability/reliability.onnx]

With --table it instead prints the per-seed ATE table of docs/reliability.md from the runs.json
of one or more bench/bench_estimator.py work folders, or from the work folders themselves
(every run there that wrote a trajectory, whichever invocation made it); a learned model measured in
its own folder is labelled by --labels; --seeds keeps only those seeds:

  .venv/bin/python bench/bench_reliability.py --table runs/bench_estimator/report/runs.json \
      runs/bench_learned --labels "" v2 [--seeds 1 2 3 4 5 6]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def finished_runs(work: Path) -> list[dict]:
    """Every run of a bench_estimator work folder that wrote a trajectory, with its scene, seed
    and variant from the folder layout (runs/<variant>/<scene>_s<seed>/run_0) and its ATE by
    the bench's own rule (bench_estimator.ate_percent against work/sequences/<scene>_s<seed>)."""
    from bench_estimator import ate_percent

    rows = []
    for traj in sorted(Path(work).glob("runs/*/*_s*/run_0/trajectory.tum")):
        run, name = traj.parent, traj.parents[1].name
        scene, _, seed = name.rpartition("_s")
        ate = ate_percent(run, Path(work) / "sequences", name)
        rows.append({"scene": scene, "seed": int(seed), "variant": traj.parents[2].name, "ate_percent": ate})
    return rows


def ate_rows(paths: list[Path], labels: list[str], seeds: list[int] | None = None) -> dict[tuple[str, str], dict[int, float]]:
    """{(scene, variant[@label]): {seed: ATE %}} from bench_estimator runs.json files or work folders."""
    out: dict[tuple[str, str], dict[int, float]] = {}
    for path, label in zip(paths, labels + [""] * (len(paths) - len(labels))):
        runs = finished_runs(path) if Path(path).is_dir() else json.loads(Path(path).read_text())
        for r in runs:
            if seeds and int(r["seed"]) not in seeds:
                continue
            name = r["variant"] + (f"@{label}" if label else "")
            out.setdefault((r["scene"], name), {})[int(r["seed"])] = float(r.get("ate_percent", math.nan))
    return out


def table_lines(rows: dict[tuple[str, str], dict[int, float]]) -> list[str]:
    """Per scene and variant: ATE % per seed, mean, median (chaotic scenes: one divergent seed
    dominates the mean), worst, and the mean against hand-made's
    (over the seeds the scene has; '-' where a variant lacks one)."""
    seeds = sorted({s for v in rows.values() for s in v})
    lines = [
        "| scene | variant | " + " | ".join(f"seed {s}" for s in seeds) + " | mean | median | worst | mean vs hand-made |",
        "|---|---|" + "---|" * (len(seeds) + 4),
    ]
    for scene, variant in sorted(rows, key=lambda k: (k[0], k[1] != "handmade", k[1])):
        ate = rows[(scene, variant)]
        own = [s for s in seeds if s in ate]
        vals = [ate[s] for s in own]
        mean = statistics.mean(vals) if vals else math.nan
        base = rows.get((scene, "handmade"), {})
        base_mean = statistics.mean([base.get(s, math.nan) for s in own]) if base else math.nan
        change = f"{100 * (mean / base_mean - 1):+.0f} %" if variant != "handmade" and base_mean == base_mean else ""
        cells = " | ".join(f"{ate[s]:.3f}" if s in ate else "-" for s in seeds)
        median = statistics.median(vals) if vals else math.nan
        lines.append(f"| {scene} | {variant} | {cells} | {mean:.3f} | {median:.3f} | {max(vals, default=math.nan):.3f} | {change} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=REPO / "models" / "reliability" / "reliability.onnx")
    ap.add_argument("--features", type=int, nargs="+", default=[50, 200, 400])
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--table", type=Path, nargs="+", help="bench_estimator runs.json files or work folders: print the ATE table")
    ap.add_argument("--labels", nargs="+", default=[], help="a label per --table file (appended to its variants)")
    ap.add_argument("--seeds", type=int, nargs="+", help="--table: only these seeds")
    a = ap.parse_args()
    if a.table:
        print("\n".join(table_lines(ate_rows(a.table, a.labels, a.seeds))))
        return 0

    from hybrid_vio.runtime import native
    from reliability_net.model import EVIDENCE_FEATURES

    native.set_cv_threads(1)
    weight = native.LearnedWeight(str(a.model))  # intra_op_threads 1: one core
    rng = np.random.default_rng(0)
    for n in a.features:
        x = np.abs(rng.normal(1.0, 1.0, size=(n, len(EVIDENCE_FEATURES)))).astype(np.float32)
        for _ in range(50):  # warm-up
            weight.weights(x)
        per_frame = []
        for _ in range(a.frames):
            t0 = time.perf_counter()
            weight.weights(x)
            per_frame.append((time.perf_counter() - t0) * 1e3)
        per_frame.sort()
        print(
            f"[bench] {n:4d} features/frame: median {statistics.median(per_frame):.4f} ms, "
            f"p99 {per_frame[int(0.99 * len(per_frame))]:.4f} ms per frame (wall, one thread, incl. the Python call)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
