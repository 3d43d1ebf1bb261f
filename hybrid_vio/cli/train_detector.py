"""``hvio train detector``: trains the species detector (detection_training/)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from hybrid_vio.cli.args import path_arg


def register_train(kinds) -> None:
    p = kinds.add_parser("detector", help="train the species detector on UODD (COCO) images")
    p.add_argument("--config", required=True, type=path_arg, help="training config (configs/train/detector.yaml)")
    p.add_argument("--data-root", type=path_arg, help="override data.root (folder with train/, val/, annotations/)")
    p.add_argument("--out-dir", "--out", dest="out_dir", type=path_arg, help="override out_dir (checkpoints, log, curves)")
    start = p.add_mutually_exclusive_group()
    start.add_argument("--fresh", action="store_true", help="ignore an existing checkpoint in out_dir and start over")
    start.add_argument(
        "--resume",
        action="store_true",
        help="continue from out_dir's last checkpoint (an error if there is none; without either flag "
        "an existing checkpoint is resumed too)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (log lines only)")
    p.add_argument("-v", "--verbose", action="store_true", help="more detail while training")
    p.set_defaults(handler=run_train_detector)


def run_train_detector(args) -> int:
    from detection_training.config import DetectorTrainConfig
    from detection_training.train import train
    from hybrid_vio.config import load_config

    cfg = load_config(args.config, DetectorTrainConfig)
    if args.data_root:
        cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, root=str(Path(args.data_root).resolve())))
    if args.out_dir:
        cfg = dataclasses.replace(cfg, out_dir=args.out_dir)
    from detection_training.train import CHECKPOINT
    from hybrid_vio.io.atomic import check_writable

    if args.resume and not (Path(cfg.out_dir) / CHECKPOINT).is_file():
        from hybrid_vio.errors import InputError

        raise InputError(f"--resume: no checkpoint {Path(cfg.out_dir) / CHECKPOINT} to resume from")
    check_writable(cfg.out_dir, folder=True)  # before the data loads and the first epoch, not after it
    from hybrid_vio.progress import Reporter

    reporter = Reporter.from_args(args)  # --no-progress: bars off, the log lines stay (they are the result)
    summary = train(
        cfg, Path(args.config).resolve().parent, resume=not args.fresh, progress=None if args.no_progress else reporter, log_fn=reporter.log
    )
    print(json.dumps({"out_dir": cfg.out_dir, "last_epoch": summary.get("epoch"), "val": summary.get("val")}, indent=1))
    return 0
