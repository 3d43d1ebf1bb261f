"""``hvio convert SRC DST --to asl|mcap|bag``: lossless, streaming, all-or-nothing conversion."""

from __future__ import annotations

import json

from hybrid_vio.cli.args import float_in, path_arg, refuse_own_input

ORDER = 20


def add_source_args(p) -> None:
    """Options to open any recording (shared with other commands that read sequences)."""
    from hybrid_vio.io import KINDS

    p.add_argument("--kind", choices=KINDS, help="source format (default: detected)")
    p.add_argument("--topic-map", type=path_arg, help="topic map YAML or a name in configs/datasets/ (haud, aqualoc)")
    p.add_argument("--calib", nargs=2, metavar=("CAMCHAIN", "IMU_YAML"), help="Kalibr camchain-imucam and imu YAML for the source")
    p.add_argument("--rig", type=path_arg, help="rig YAML (hvio calib import) for the source")
    p.add_argument("--groundtruth", type=path_arg, help="AQUALOC COLMAP trajectory (default: found in *_groundtruth_files/)")
    p.add_argument("--max-imu-gap-ms", type=float_in(0.0, lo_open=True, unit=" ms"), help="longest IMU gap accepted (default 100 ms)")


def open_from_args(args):
    from hybrid_vio.io import open_sequence

    gap = None if args.max_imu_gap_ms is None else int(args.max_imu_gap_ms * 1e6)
    return open_sequence(
        args.src,
        kind=args.kind,
        topic_map=args.topic_map,
        calib=tuple(args.calib) if args.calib else None,
        rig=args.rig,
        groundtruth=args.groundtruth,
        max_imu_gap_ns=gap,
    )


def register(sub) -> None:
    p = sub.add_parser("convert", help="convert a recording (ASL/EuRoC, AQUALOC, HAUD, bag, MCAP) to asl, mcap or bag")
    p.add_argument("src", type=path_arg, help="ASL folder, AQUALOC raw folder, ROS 1 bag or MCAP file")
    p.add_argument(
        "dst", type=path_arg, help="output folder (asl) or file (mcap, bag); built under a temporary name and renamed at the end"
    )
    p.add_argument("--to", required=True, choices=("asl", "mcap", "bag"))
    add_source_args(p)
    p.add_argument("--out-topic-map", type=path_arg, help="topic map of the output bag/MCAP (default: hybrid_vio's /cam0/image ...)")
    p.add_argument("--ros1", action="store_true", help="MCAP with ROS 1 messages instead of ROS 2")
    p.add_argument("--no-embed-rig", action="store_true", help="do not store the rig in the output bag/MCAP")
    p.add_argument("--overwrite", action="store_true", help="replace DST if it exists (never the source itself)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (as --quiet)")
    from hybrid_vio.progress import add_progress_args

    add_progress_args(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    import dataclasses

    from hybrid_vio.io.convert import convert
    from hybrid_vio.io.topic_map import load_topic_map
    from hybrid_vio.progress import Reporter

    refuse_own_input(
        "DST",
        args.dst,
        {
            "SRC": args.src,
            "--topic-map": args.topic_map,
            "--calib": args.calib,
            "--rig": args.rig,
            "--groundtruth": args.groundtruth,
            "--out-topic-map": args.out_topic_map,
        },
    )
    from hybrid_vio.io.atomic import check_writable

    check_writable(args.dst, folder=True)  # names DST, not the writer's temporary file
    seq = open_from_args(args)
    out_map = load_topic_map(args.out_topic_map) if args.out_topic_map else None
    total = _estimate(seq)
    with Reporter.from_args(args).bar(f"{args.src} -> {args.to}", total, "msg") as bar:
        stats = convert(
            seq,
            args.dst,
            args.to,
            overwrite=args.overwrite,
            topic_map=out_map,
            ros_version=1 if args.ros1 else 2,
            embed_rig=not args.no_embed_rig,
            progress=lambda _m: bar.update(1),
        )
    out = {"written": args.dst, "to": args.to, **dataclasses.asdict(stats), "source": seq.describe(), "notes": seq.report.notes}
    print(json.dumps(out, indent=2))
    return 0


def _estimate(seq) -> int | None:
    """Message count for the progress bar, from the container's index where there is one."""
    counts = getattr(getattr(seq, "container", None), "counts", None)
    if counts and hasattr(seq, "topic_map"):
        tm = seq.topic_map
        return sum(counts.get(t, 0) for t in [tm.imu, tm.pressure, tm.depth, *(c.image for c in tm.cameras)] if t)
    return None
