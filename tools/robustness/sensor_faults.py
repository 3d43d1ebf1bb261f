"""Runs every sensor fault of hybrid_vio.sim.faults through `hvio-run run` on a simulated tank
survey and writes the outcome table (status, exit code, reasons, ATE per segment, largest step)
to docs/robustness_faults.md.

    .venv/bin/python tools/robustness/sensor_faults.py --duration 20 --seed 1
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from hybrid_vio.io.trajectory_formats import read_euroc_csv  # noqa: E402
from hybrid_vio.runtime import hvio_run_path  # noqa: E402
from hybrid_vio.sim.faults import GT_CSV, Fault, inject, original_stamp_ns, segment_errors, span_error  # noqa: E402


def cases(duration_s: float) -> list[Fault]:
    at = duration_s / 2
    return [
        Fault("clean"),
        Fault("clock_jump", at, 3600.0),
        Fault("clock_jump", at, 7.0e9),
        Fault("stamp_outlier", at, 7.0e18),
        Fault("imu_spikes", at, 5),
        Fault("imu_nan", at, 5),
        Fault("imu_gap", at, 1.0),
        Fault("cam0_missing"),
        Fault("cam1_short", at),
        Fault("imu_short", at),
    ]


def run_case(seq: Path, fault: Fault, work: Path, config: Path) -> dict:
    name = f"{fault.kind}_{fault.at_s:g}_{fault.size:g}"
    faulted = inject(seq, work / f"seq_{name}", fault)
    out = work / f"run_{name}"
    proc = subprocess.run(
        [hvio_run_path(), "run", "--seq", str(faulted), "--config", str(config), "--out", str(out)], capture_output=True, text=True
    )
    row = {"case": fault.label(), "exit": proc.returncode, "stderr": proc.stderr.strip().splitlines()[-1:] or [""]}
    info_path = out / "run.json"
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    row["status"] = info.get("status", "-")
    row["reasons"] = info.get("reasons", [])
    row["segments"] = []
    if (out / "trajectory.tum").exists() and info.get("counts", {}).get("frames", 0) > 0:
        gt = read_euroc_csv(faulted / "mav0" / GT_CSV)
        row["segments"] = [s.__dict__ for s in segment_errors(out, gt)]
    row["run"] = str(out)
    return row


def add_clean_spans(row: dict, fault: Fault, clean: dict, gt, t_imu0_ns: int) -> None:
    """The clean run's ATE on the span of each of the row's segments (its own SE3 alignment): what
    "within 5x the clean run on the segment" compares with. ``gt``: the clean recording's truth;
    ``t_imu0_ns``: its first IMU stamp, the clock the faults are placed on."""
    for s in row["segments"]:
        if s["n_poses"] < 3:
            s["clean_ate_m"] = float("nan")
            continue
        t0, t1 = (original_stamp_ns(fault, s[k], t_imu0_ns) for k in ("t_first_pose_ns", "t_last_pose_ns"))
        s["clean_ate_m"] = span_error(clean["run"], gt, t0, t1).ate_rmse_m


def first_imu_stamp_ns(seq: Path) -> int:
    with open(seq / "mav0" / "imu0" / "data.csv") as f:
        return int(next(line for line in f if not line.startswith("#")).split(",")[0])


def table(rows: list[dict], duration_s: float, seed: int, late_starts: list[float]) -> str:
    clean = rows[0]["segments"][0]["ate_rmse_m"] if rows[0]["segments"] else float("nan")
    lines = [
        f"## Sensor faults (tank_survey, {duration_s:g} s, seed {seed}, `hvio-run run`)",
        "",
        "Produced by `.venv/bin/python tools/robustness/sensor_faults.py "
        f"--duration {duration_s:g} --seed {seed}"
        + (" --late-starts " + " ".join(f"{s:g}" for s in late_starts) if late_starts else "")
        + "`. ATE: SE3-aligned per segment (a restart of the estimator "
        f"starts a new world frame); the clean run's ATE is {clean:.3f} m.",
        "",
        "x clean: the segment's ATE over the clean run's on the same span (aligned on its own).",
        "",
        "| case | status | exit | segments: poses, ATE m (clean on the span m, x clean, % of path) | largest step m | reasons |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        segs = (
            "; ".join(
                f"{s['n_poses']}, {s['ate_rmse_m']:.3f} ({s['clean_ate_m']:.3f}, "
                f"{s['ate_rmse_m'] / s['clean_ate_m']:.1f}x, "
                f"{100 * s['ate_rmse_m'] / max(s['path_m'], 1e-9):.2f} % of path)"
                for s in r["segments"]
            )
            or "-"
        )
        step = max((s["max_step_m"] for s in r["segments"]), default=float("nan"))
        reasons = "; ".join(r["reasons"]) or "-"
        lines.append(f"| {r['case']} | {r['status']} | {r['exit']} | {segs} | {step:.3f} | {reasons} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scale", type=float, default=1.0, help="image scale of the simulation")
    ap.add_argument("--out", default=str(REPO / "docs" / "robustness_faults.md"))
    ap.add_argument(
        "--late-starts",
        type=float,
        nargs="*",
        default=[],
        help="also run the recording cut to start at these seconds (no fault), ATE printed",
    )
    args = ap.parse_args()
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        simulate(load_scene("tank_survey"), seed=args.seed, out_dir=work / "seq", duration_s=args.duration, render_scale=args.scale)
        config = REPO / "configs" / "runtime" / "tank_survey.yaml"
        rows = []
        gt, t_imu0_ns = read_euroc_csv(work / "seq" / "mav0" / GT_CSV), first_imu_stamp_ns(work / "seq")
        for fault in cases(args.duration) + [Fault("late_start", s) for s in args.late_starts]:
            rows.append(run_case(work / "seq", fault, work, config))
            add_clean_spans(rows[-1], fault, rows[0], gt, t_imu0_ns)
            print(json.dumps({k: rows[-1][k] for k in ("case", "status", "exit")}), flush=True)
    text = table(rows, args.duration, args.seed, args.late_starts)
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
