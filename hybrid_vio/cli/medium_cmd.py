"""``hvio medium fit``: the water's attenuation and veiling light per channel (method.md M7),
fitted from pixels of known distance; writes medium.json and the restored images (M8)."""

from __future__ import annotations

from pathlib import Path

from hybrid_vio.cli.args import int_in

ORDER = 60


def register(sub) -> None:
    p = sub.add_parser("medium", help="fit the water's image formation (beta_c, B_c) and restore images")
    s = p.add_subparsers(dest="medium_command", metavar="SUBCOMMAND")
    s.required = True
    f = s.add_parser("fit", help="fit beta_c, B_c from (pixel, distance) pairs; write medium.json")
    src = f.add_mutually_exclusive_group(required=True)
    src.add_argument("--seq", help="ASL sequence with depth maps (the simulator's mav0/camK/depth)")
    src.add_argument("--image", action="append", help="real frame (8-bit PNG); repeat, with --depth each")
    f.add_argument("--depth", action="append", default=[], help="metric depth map of each --image (float TIFF, m)")
    f.add_argument(
        "--model",
        choices=("m7", "seathru", "lamps"),
        default="lamps",
        help="m7: the paper's; seathru: separate backscatter/direct coefficients; lamps: m7 + the vehicle's lamps (default)",
    )
    f.add_argument("--frames", type=int_in(1, 200), default=8, help="frames of --seq used (evenly spaced)")
    f.add_argument("--cam", type=int_in(0, 3), default=0, help="camera of --seq")
    f.add_argument("--out", required=True, help="medium.json to write")
    f.add_argument("--png-dir", help="folder for the input|restored PNGs (default: beside --out)")
    f.set_defaults(handler=run_fit)


def run_fit(args) -> int:
    import json

    from hybrid_vio.medium.report import fit_frames, medium_doc, write_doc, write_restored
    from hybrid_vio.medium.samples import real_frames, sequence_frames

    if args.seq:
        frames = sequence_frames(Path(args.seq), args.frames, args.cam)
    else:
        frames = real_frames([Path(p) for p in args.image], [Path(p) for p in args.depth])
    fits = fit_frames(frames, args.model)
    doc = medium_doc(frames, fits)
    out = Path(args.out)
    png_dir = Path(args.png_dir) if args.png_dir else out.parent / f"{out.stem}_restored"
    doc["restored"] = write_restored(frames, fits, png_dir)
    doc["restored_dir"] = str(png_dir)
    write_doc(out, doc)
    brief = {k: doc[k] for k in ("model", "beta_per_m", "B", "beta_B_per_m") if k in doc}
    brief.update({k: doc[k] for k in ("truth", "rel_error") if k in doc})
    print(json.dumps(brief, indent=1))
    return 0
