"""``hvio run``: the onboard pipeline (C++ front-end + estimator) on any recording.

The estimator lives in C++ only: this command runs it in process through the extension.
An ASL folder goes through the C++ ASL source (the same code as ``hvio-run run``); every other
format the package reads (MCAP ROS 2 / ROS 1, ROS 1 bags with topic maps, AQUALOC raw and
bags, HAUD) is streamed message by message from its Python reader into the same C++ run,
without an ASL copy on disk. The run folder is written beside ``--out`` and moved there
complete (docs/architecture.md).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ORDER = 30
SENSOR_TAIL_NS = 100_000_000  # IMU and pressure pushed 0.1 s past the last frame (as the C++ ASL source)


def register(sub) -> None:
    from hybrid_vio.cli.args import float_in
    from hybrid_vio.io import KINDS

    p = sub.add_parser("run", help="run the estimator on a recording and write a run folder",
                       description="Front-end + visual-inertial estimator on a recording: an ASL/EuRoC folder, an "
                                   "MCAP file, a ROS 1 bag, an AQUALOC raw archive or bag. Writes trajectory.tum "
                                   "(every frame, T_w_b, body = IMU), keyframes.tum, landmarks.ply, timing.csv, "
                                   "run.json (status, config echo, versions, events) and run.mcap into --out. "
                                   "Exit code 5 when run.json's status is 'failed'.")
    p.add_argument("--seq", required=True, help="recording: ASL folder, MCAP, ROS 1 bag, AQUALOC raw folder or bag")
    p.add_argument("--config", required=True, help="runtime config, configs/runtime/<name>.yaml")
    p.add_argument("--out", required=True, help="run folder to write")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one config key (repeatable), checked as a line of the file; echoed in run.json")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists and is not empty")
    p.add_argument("--max-duration-s", type=float_in(0.0, unit="s"), default=0.0,
                   help="stop after this much sequence time (0: all)")
    p.add_argument("--no-mcap", action="store_true", help="skip run.mcap (poses, landmarks, images for Foxglove)")
    p.add_argument("--kind", choices=KINDS, help="recording format (default: detected)")
    p.add_argument("--topic-map", help="topic map YAML or a name in configs/datasets/ (haud, aqualoc)")
    p.add_argument("--calib", nargs=2, metavar=("CAMCHAIN", "IMU_YAML"),
                   help="Kalibr camchain-imucam and imu YAML for the recording")
    p.add_argument("--rig", help="rig YAML (hvio calib import) for the recording")
    p.set_defaults(handler=run)


def _calibrations(rig):
    from hybrid_vio.runtime import native

    return [native.CameraCalibration(c.name, c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.distortion_model,
                                     list(c.distortion), c.T_b_c) for c in rig.cameras]


def stream_sequence(seq, run, max_duration_s: float = 0.0) -> None:
    """Pushes a reader's messages (time order, images still encoded) into a native RecordingRun."""
    from hybrid_vio.data.encoded import EncodedFrame
    from hybrid_vio.data.messages import ImuSample

    t_end = None
    for m in seq.iter_encoded():
        if t_end is not None and m.t_ns > t_end + SENSOR_TAIL_NS:
            break
        if isinstance(m, ImuSample):
            ok = run.push_imu(m.t_ns, m.gyro_b_radps, m.accel_b_mps2)
        elif isinstance(m, EncodedFrame):
            if t_end is None and max_duration_s > 0:
                t_end = m.t_ns + int(round(max_duration_s * 1e9))
            if t_end is not None and m.t_ns > t_end:
                continue
            img = m.image
            if img.format in ("png", "jpeg"):
                ok = run.push_encoded_image(m.t_ns, m.cam_id, img.data, img.source)
            else:
                ok = run.push_pixels(m.t_ns, m.cam_id, img.decode(), img.source)
        else:
            ok = run.push_pressure(m.t_ns, m.pressure_pa, m.depth_m)
        if not ok:
            return


def _run_stream(args, kind: str, out_dir: str) -> dict:
    from hybrid_vio.io import open_sequence
    from hybrid_vio.runtime import native

    # The pipeline judges gaps and jumps itself (events, segments): the reader passes them on.
    seq = open_sequence(args.seq, kind=kind, topic_map=args.topic_map,
                        calib=tuple(args.calib) if args.calib else None, rig=args.rig, max_imu_gap_ns=None)
    context = {"sequence": str(args.seq), "source_format": kind, "config_path": str(args.config)}
    run = native.RecordingRun(out_dir, str(args.config), _calibrations(seq.rig), context, args.overrides)
    try:
        stream_sequence(seq, run, args.max_duration_s)
    except BaseException:
        run.cancel()
        raise
    run.add_source_notes(list(seq.report.notes), int(seq.report.missing_images))
    return run.finish()


def run(args) -> int:
    from hybrid_vio.config import RuntimeConfig, load_config
    from hybrid_vio.errors import InputError
    from hybrid_vio.io.open_sequence import detect_kind
    from hybrid_vio.runtime import native

    load_config(args.config, RuntimeConfig, overrides=args.overrides)  # clear errors before anything runs
    seq_path = Path(args.seq)
    if not seq_path.exists():
        raise InputError(f"{seq_path}: no such file or folder (--seq)")
    kind = args.kind or detect_kind(seq_path)
    folder = native.StagedFolder(str(args.out), args.overwrite)
    try:
        if kind == "asl":
            summary = native.run_sequence(str(seq_path), str(args.config), folder.path, args.max_duration_s,
                                          args.overrides)
        else:
            summary = _run_stream(args, kind, folder.path)
    except KeyboardInterrupt:
        if (Path(folder.path) / "run.json").exists():
            folder.commit()  # the interrupted run says so in its run.json
        raise
    except Exception:
        if (Path(folder.path) / "run.json").exists():
            folder.commit()  # the failed run's run.json says why
        raise
    if not args.no_mcap and (Path(folder.path) / "trajectory.tum").exists():
        from hybrid_vio.io.run_mcap import write_run_mcap

        write_run_mcap(folder.path, seq_path if kind == "asl" else None)
    folder.commit()
    return _report(args.out, summary)


def _report(out: str, summary: dict) -> int:
    print(json.dumps({"run": str(out), "status": summary["status"], "counts": summary["counts"],
                      "timing": summary["timing"],
                      "failures": {k: v for k, v in summary["failures"].items() if k != "bad_frames"}}, indent=2))
    if summary["status"] != "ok":
        print(f"hvio run: {summary['status']}: " + "; ".join(summary.get("reasons", [])), file=sys.stderr)
    return 5 if summary["status"] == "failed" else 0
