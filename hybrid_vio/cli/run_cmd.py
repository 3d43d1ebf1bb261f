"""``hvio run``: the onboard pipeline (C++ front-end + estimator) on a sequence.

The estimator lives in C++ only: this command calls it in process through the extension
(the same code as ``hvio-run run``) and writes the run folder of docs/architecture.md.
"""

from __future__ import annotations

import json
from pathlib import Path

ORDER = 30


def register(sub) -> None:
    p = sub.add_parser("run", help="run the estimator on a sequence and write a run folder",
                       description="Front-end + visual-inertial estimator on an ASL/EuRoC folder. Writes "
                                   "trajectory.tum (every frame, T_w_b, body = IMU), keyframes.tum, landmarks.ply, "
                                   "timing.csv, run.json (config echo, versions, events, failures) and run.mcap (for Foxglove) into --out.")
    p.add_argument("--seq", required=True, help="ASL / EuRoC folder (e.g. written by hvio simulate or hvio convert)")
    p.add_argument("--config", required=True, help="runtime config, configs/runtime/<name>.yaml")
    p.add_argument("--out", required=True, help="run folder to write")
    p.add_argument("--max-duration-s", type=float, default=0.0, help="stop after this much sequence time (0: all)")
    p.add_argument("--no-mcap", action="store_true", help="skip run.mcap (poses, landmarks, images for Foxglove)")
    p.set_defaults(handler=run)


def run(args) -> int:
    from hybrid_vio.config import RuntimeConfig, load_config
    from hybrid_vio.errors import RuntimeFailure
    from hybrid_vio.runtime import native

    load_config(args.config, RuntimeConfig)  # typed check in Python first: clear errors, no run
    out = Path(args.out)
    try:
        summary = native.run_sequence(str(args.seq), str(args.config), str(out), args.max_duration_s)
    except RuntimeFailure as exc:
        # The runtime stopped: say so in run.json so that suites mark this run failed.
        out.mkdir(parents=True, exist_ok=True)
        tmp = out / "run.json.tmp"
        tmp.write_text(json.dumps({"status": "failed", "error": str(exc), "sequence": str(args.seq),
                                   "config_path": str(args.config)}, indent=2))
        tmp.replace(out / "run.json")
        raise
    if not args.no_mcap:
        from hybrid_vio.io.run_mcap import write_run_mcap

        write_run_mcap(out, args.seq)
    print(json.dumps({"run": str(out), "counts": summary["counts"], "timing": summary["timing"],
                      "failures": {k: v for k, v in summary["failures"].items() if k != "bad_frames"}}, indent=2))
    return 0
