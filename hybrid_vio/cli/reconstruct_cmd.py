"""``hvio reconstruct``: one specimen as 3D Gaussians from the survey's keyframes: PLY,
morphometrics, held-out renders (method.md section 3, docs/reconstruction.md)."""

from __future__ import annotations

from pathlib import Path

from hybrid_vio.cli.args import float_in, int_in

ORDER = 61


def register(sub) -> None:
    p = sub.add_parser("reconstruct", help="reconstruct one animal as 3D Gaussians; measure it")
    p.add_argument("--seq", required=True, help="simulated ASL sequence (depth maps, animals.json, sim.json)")
    p.add_argument(
        "--animal",
        type=int_in(0, None),
        required=True,
        help="animal id: the sequence's animals.json, or with --run the census's animals.csv",
    )
    p.add_argument(
        "--run",
        help="an estimated run (hvio-run's folder): poses from its trajectory, the animal's box from its census; "
        "omitted: the simulator's poses and annotation",
    )
    p.add_argument(
        "--medium", help="medium.json of `hvio medium fit` for the radiance correction (M8); omitted: the images are used as they are"
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--iters", type=int_in(10, 100000), default=1500, help="training iterations")
    p.add_argument("--time-budget", type=float_in(1, None), default=110.0, help="stop training after this many s")
    p.add_argument("--views", type=int_in(4, 200), default=24, help="keyframes used (a quarter held out)")
    p.add_argument("--threads", type=int_in(0, 64), default=0, help="rasteriser threads (0: all cores)")
    p.add_argument(
        "--oracle-target",
        action="store_true",
        help="evaluation only: train on the simulator's true radiance (the splats' upper bound)",
    )
    p.add_argument(
        "--no-lamp-shading",
        action="store_true",
        help="one colour per Gaussian (default: a part lit by the vehicle's lamps, predicted per view)",
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    import json

    from hybrid_vio.errors import UsageError
    from hybrid_vio.medium.report import load_medium
    from hybrid_vio.reconstruct.pipeline import reconstruct
    from hybrid_vio.splat.train import TrainConfig

    if args.oracle_target and args.medium:
        raise UsageError("--oracle-target trains on the true radiance: --medium has nothing to correct")
    medium = load_medium(args.medium) if args.medium else None
    cfg = TrainConfig(iters=args.iters, time_budget_s=args.time_budget, threads=args.threads)
    m = reconstruct(
        Path(args.seq),
        args.animal,
        medium,
        Path(args.out),
        cfg,
        max_views=args.views,
        oracle_target=args.oracle_target,
        lamp_shading=not args.no_lamp_shading,
        run_dir=Path(args.run) if args.run else None,
    )
    print(json.dumps({k: m[k] for k in ("psnr_db_mean", "ssim_mean", "train_s", "gaussians", "iterations")}, indent=1))
    return 0
