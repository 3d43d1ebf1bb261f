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

from hybrid_vio.progress import Reporter, add_progress_args

ORDER = 30
SENSOR_TAIL_NS = 100_000_000  # IMU and pressure pushed 0.1 s past the last frame (as the C++ ASL source)


def register(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run the estimator on a recording and write a run folder",
        description="Front-end + visual-inertial estimator on a recording: an ASL/EuRoC folder, an "
        "MCAP file, a ROS 1 bag, an AQUALOC raw archive or bag. Writes trajectory.tum "
        "(every frame, T_w_b, body = IMU), keyframes.tum, landmarks.ply, timing.csv, "
        "run.json (status, config echo, versions, events) and run.mcap into --out. "
        "Exit code 5 when run.json's status is 'failed'.",
    )
    add_pipeline_args(p)
    p.add_argument("--out", required=True, help="run folder to write")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists and is not empty")
    p.add_argument("--no-mcap", action="store_true", help="skip run.mcap (poses, landmarks, images for Foxglove)")
    p.add_argument(
        "--oracle-boxes",
        action="store_true",
        help="census on the simulator's true boxes (the sequence's mav0/cam0/annotations.json) instead "
        "of the detector: separates detector errors from mapping errors (docs/census.md)",
    )
    add_progress_args(p)
    p.set_defaults(handler=run)


def add_pipeline_args(p) -> None:
    """The recording, the config and how to read them (shared with ``hvio survey``)."""
    from hybrid_vio.cli.args import float_in
    from hybrid_vio.io import KINDS

    p.add_argument("--seq", required=True, help="recording: ASL folder, MCAP, ROS 1 bag, AQUALOC raw folder or bag")
    p.add_argument("--config", required=True, help="runtime config, configs/runtime/<name>.yaml")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one config key (repeatable), checked as a line of the file; echoed in run.json",
    )
    p.add_argument("--max-duration-s", type=float_in(0.0, unit="s"), default=0.0, help="stop after this much sequence time (0: all)")
    p.add_argument("--kind", choices=KINDS, help="recording format (default: detected)")
    p.add_argument("--topic-map", help="topic map YAML or a name in configs/datasets/ (haud, aqualoc)")
    p.add_argument("--calib", nargs=2, metavar=("CAMCHAIN", "IMU_YAML"), help="Kalibr camchain-imucam and imu YAML for the recording")
    p.add_argument("--rig", help="rig YAML (hvio calib import) for the recording")


def _calibrations(rig):
    from hybrid_vio.runtime import native

    return [
        native.CameraCalibration(c.name, c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.distortion_model, list(c.distortion), c.T_b_c)
        for c in rig.cameras
    ]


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
    seq = open_sequence(
        args.seq, kind=kind, topic_map=args.topic_map, calib=tuple(args.calib) if args.calib else None, rig=args.rig, max_imu_gap_ns=None
    )
    context = {"sequence": str(args.seq), "source_format": kind, "config_path": str(args.config)}
    run = native.RecordingRun(out_dir, str(args.config), _calibrations(seq.rig), context, args.overrides)
    try:
        stream_sequence(seq, run, args.max_duration_s)
    except BaseException:
        run.cancel()
        raise
    run.add_source_notes(list(seq.report.notes), int(seq.report.missing_images))
    return run.finish()


def check_inputs(args) -> str:
    """The config and the recording, checked before anything runs; returns the recording's kind."""
    from hybrid_vio.config import RuntimeConfig, load_config
    from hybrid_vio.errors import InputError
    from hybrid_vio.io.open_sequence import detect_kind

    load_config(args.config, RuntimeConfig, overrides=args.overrides)  # clear errors before anything runs
    seq_path = Path(args.seq)
    if not seq_path.exists():
        raise InputError(f"{seq_path}: no such file or folder (--seq)")
    return args.kind or detect_kind(seq_path)


def run_pipeline(args, kind: str, out: str, overwrite: bool, mcap: bool, reporter: Reporter) -> dict:
    """The run folder ``out`` (staged, committed whole; a failed run's run.json is kept);
    returns run.json's content. Progress is read from the frames the runtime has timed."""
    from hybrid_vio.runtime import native

    seq_path = Path(args.seq)
    folder = native.StagedFolder(str(out), overwrite)
    total = _frame_count(seq_path, kind) if not args.max_duration_s else None
    try:
        with _FrameWatcher(Path(folder.path) / "timing.csv.partial", reporter.bar("run", total, "frame")):
            if kind == "asl":
                summary = native.run_sequence(str(seq_path), str(args.config), folder.path, args.max_duration_s, args.overrides)
            else:
                summary = _run_stream(args, kind, folder.path)
    except BaseException:  # Ctrl-C too: the interrupted or failed run says so in its run.json
        if (Path(folder.path) / "run.json").exists():
            folder.commit()
        raise
    if (Path(folder.path) / "census.json").exists() and summary.get("status") != "failed":  # docs/census.md
        from hybrid_vio.census.density_map import write_density_map

        write_density_map(folder.path)
    if mcap and (Path(folder.path) / "trajectory.tum").exists():
        from hybrid_vio.io.run_mcap import write_run_mcap

        reporter.detail(f"[run] writing {out}/run.mcap")
        write_run_mcap(folder.path, seq_path if kind == "asl" else None)
    folder.commit()
    return summary


def _frame_count(seq_path: Path, kind: str) -> int | None:
    """Frames of cam0 for the progress bar where the recording lists them (ASL data.csv)."""
    csv = seq_path / "mav0" / "cam0" / "data.csv"
    if kind != "asl" or not csv.is_file():
        return None
    with open(csv, "rb") as f:
        return sum(1 for line in f if line.strip() and not line.startswith(b"#"))


class _FrameWatcher:
    """Counts the rows the runtime appends to timing.csv (one per frame) into a progress bar,
    from a thread of its own: the run itself is one C++ call without a callback."""

    POLL_S = 0.5

    def __init__(self, partial: Path, bar) -> None:
        import threading

        self.partial, self.bar, self.offset, self.rows = partial, bar, 0, -1  # -1: the header row
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join()
        self._read(self.partial.with_suffix(""))  # the rows written after the last poll, under the final name
        self.bar.close()

    def _loop(self) -> None:
        while not self.stop.wait(self.POLL_S):
            self._read(self.partial)

    def _read(self, path: Path) -> None:
        try:
            with open(path, "rb") as f:
                f.seek(self.offset)
                chunk = f.read()
        except OSError:
            return  # not made yet, or renamed at the end
        self.offset += len(chunk)
        self.rows += chunk.count(b"\n")
        self.bar.set(max(0, self.rows))


def run(args) -> int:
    if getattr(args, "oracle_boxes", False):
        from hybrid_vio.census.oracle import oracle_overrides

        args.overrides = [*args.overrides, *oracle_overrides(Path(args.seq))]
    kind = check_inputs(args)
    summary = run_pipeline(args, kind, args.out, args.overwrite, not args.no_mcap, Reporter.from_args(args))
    return _report(args.out, summary)


def _report(out: str, summary: dict) -> int:
    print(
        json.dumps(
            {
                "run": str(out),
                "status": summary["status"],
                "counts": summary["counts"],
                "timing": summary["timing"],
                "failures": {k: v for k, v in summary["failures"].items() if k != "bad_frames"},
            },
            indent=2,
        )
    )
    if summary["status"] != "ok":
        print(f"hvio run: {summary['status']}: " + "; ".join(summary.get("reasons", [])), file=sys.stderr)
    return 5 if summary["status"] == "failed" else 0
