"""``hvio simulate``: a ground-truth underwater sequence (ASL layout) from a bench scene.

    hvio simulate --scene tank_survey --seed 0 --short --out runs/sim/tank

Scenes are configs/bench/<scene>.yaml (or a path to a scene YAML). See docs/simulator.md.
"""

from __future__ import annotations

import json
from pathlib import Path

from hybrid_vio.cli.args import float_in, int_in, path_arg, refuse_own_input
from hybrid_vio.progress import Reporter, add_progress_args

ORDER = 20


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="simulate a ground-truth underwater sequence (stereo/mono + IMU + pressure + animals) into an ASL folder"
    )
    p.add_argument("--scene", required=True, help="bench scene name (configs/bench/<name>.yaml) or a scene .yaml")
    p.add_argument("--seed", type=int_in(0), default=0, help="random seed (same seed, same bytes)")
    p.add_argument(
        "--duration", type=float_in(0.0, lo_open=True, unit=" s"), default=None, help="seconds to simulate (default: the scene's)"
    )
    p.add_argument("--short", action="store_true", help="the scene's short variant (seconds to generate)")
    p.add_argument("--out", required=True, type=path_arg, help="output folder (written atomically)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--no-depth", action="store_true", help="do not write the per-frame depth maps")
    p.add_argument("--noise-free-imu", action="store_true", help="IMU without noise and bias (checks)")
    p.add_argument("--scale", type=float_in(0.1, 1.0), default=1.0, help="image resolution scale (0.1..1; intrinsics follow)")
    p.add_argument(
        "--workers",
        type=int_in(0, 64),
        default=0,
        help="render in N processes (same bytes for any N); 0 = one per core for runs of 120+ frames",
    )
    p.add_argument(
        "--bag", choices=("aqualoc", "haud"), help="also write OUT.bag, a ROS 1 bag with that dataset's topic map (configs/datasets/)"
    )
    add_progress_args(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from hybrid_vio.io.atomic import check_replaceable, check_writable, publish_mode

    bag = f"{str(args.out).rstrip('/')}.bag" if args.bag else None
    refuse_own_input("--out", args.out, {"--scene": args.scene})
    refuse_own_input("OUT.bag", bag, {"--scene": args.scene})
    check_replaceable(Path(args.out), args.overwrite)  # before the simulator loads and renders
    check_writable(args.out, folder=True)
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    scene = load_scene(args.scene)

    with Reporter.from_args(args).bar("simulate", None, "frame") as bar:

        def progress(i: int, n: int) -> None:
            bar.total = n
            bar.set(i)

        summary = simulate(
            scene,
            args.seed,
            args.out,
            duration_s=args.duration,
            short=args.short,
            write_depth=not args.no_depth,
            imu_noise=not args.noise_free_imu,
            overwrite=args.overwrite,
            render_scale=args.scale,
            progress=progress,
            workers=args.workers,
        )
    publish_mode(args.out)  # written through a mkdtemp folder (0700)
    if args.bag:
        # Through the data issue's converter: one bag writer in the project.
        from hybrid_vio.io.asl import AslSequence
        from hybrid_vio.io.convert import convert
        from hybrid_vio.io.topic_map import load_topic_map

        convert(AslSequence(args.out), bag, "bag", overwrite=args.overwrite, topic_map=load_topic_map(args.bag))
        summary["bag"] = bag
    print(json.dumps({"written": args.out, **summary}, indent=1))
    return 0
