"""``hvio calib import``: Kalibr or EuRoC calibration -> a rig YAML the runtime reads."""

from __future__ import annotations

import json
import os
from pathlib import Path

from hybrid_vio.cli.args import float_in, path_arg, refuse_own_input

ORDER = 25


def register(sub) -> None:
    p = sub.add_parser("calib", help="import calibration (Kalibr, EuRoC sensor.yaml, a recording) into a rig YAML")
    kinds = p.add_subparsers(dest="calib_action", metavar="ACTION")
    kinds.required = True
    i = kinds.add_parser("import", help="write a rig YAML (configs/-style, strict) from calibration files")
    src = i.add_mutually_exclusive_group(required=True)
    src.add_argument("--kalibr", nargs=2, metavar=("CAMCHAIN_IMUCAM", "IMU_YAML"), help="Kalibr camchain-imucam + imu YAML")
    src.add_argument("--euroc", metavar="MAV0", type=path_arg, help="EuRoC/ASL folder (reads camK/ and imu0/ sensor.yaml)")
    src.add_argument("--from-sequence", metavar="SRC", type=path_arg, help="any recording hvio reads (its rig)")
    i.add_argument("--name", help="rig name (default: from the source)")
    i.add_argument("--camera-rate-hz", type=float_in(0.0, lo_open=True, unit=" Hz"), default=20.0, help="camera rate for Kalibr input")
    i.add_argument("--out", required=True, type=path_arg, help="output rig YAML")
    i.set_defaults(handler=run_import)
    s = kinds.add_parser("show", help="load a rig YAML strictly and print it")
    s.add_argument("rig", type=path_arg)
    s.set_defaults(handler=run_show)


def run_import(args) -> int:
    import dataclasses

    from hybrid_vio.data.rig import Rig
    from hybrid_vio.io.rig_yaml import write_rig

    refuse_own_input("--out", args.out, {"--kalibr": args.kalibr, "--euroc": args.euroc, "--from-sequence": args.from_sequence})
    from hybrid_vio.io.atomic import check_writable, file_mode

    check_writable(args.out)
    if args.kalibr:
        from hybrid_vio.io.kalibr import read_camchain, read_imu_yaml

        camchain, imu = args.kalibr
        rig = Rig(
            name=args.name or Path(camchain).stem, cameras=read_camchain(camchain, rate_hz=args.camera_rate_hz), imu=read_imu_yaml(imu)
        )
        origin = f"Kalibr {camchain} + {imu}"
    else:
        from hybrid_vio.io import open_sequence

        src = args.euroc or args.from_sequence
        rig = open_sequence(src, kind="asl" if args.euroc else None).rig
        origin = src
    if args.name:
        rig = dataclasses.replace(rig, name=args.name)
    write_rig(rig, args.out, comment=f"imported from {origin}")
    os.chmod(args.out, file_mode())  # write_rig goes through mkstemp (0600): the umask's mode, as any output
    print(json.dumps({"written": args.out, "rig": rig.name, "cameras": [c.name for c in rig.cameras]}))
    return 0


def run_show(args) -> int:
    from hybrid_vio.io.rig_yaml import load_rig, rig_to_yaml

    print(rig_to_yaml(load_rig(args.rig)), end="")
    return 0
