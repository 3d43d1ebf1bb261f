"""``hvio train reliability``: collects simulated observations, trains and exports reliability_net."""

from __future__ import annotations

import json
from pathlib import Path

from hybrid_vio.cli.args import path_arg


def register_train(kinds) -> None:
    p = kinds.add_parser("reliability", help="train the learned reliability weight on the simulator's truth")
    p.add_argument("--config", required=True, type=path_arg, help="training config (configs/train/reliability.yaml)")
    p.add_argument("--out", required=True, type=path_arg, help="output folder (rounds, reliability.onnx, log, plot)")
    p.add_argument("--resume", action="store_true", help="keep what an earlier run of --out finished")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (log lines only)")
    p.set_defaults(handler=run_train_reliability)


def run_train_reliability(args) -> int:
    from tqdm import tqdm

    from hybrid_vio.config import load_config
    from hybrid_vio.io.atomic import check_writable
    from reliability_net.config import ReliabilityTrainConfig
    from reliability_net.rounds import train_rounds

    cfg = load_config(args.config, ReliabilityTrainConfig)
    check_writable(args.out, folder=True)
    n_jobs = cfg.rounds * (len(cfg.scenes) * len(cfg.train_seeds) + len(cfg.dev_scenes or cfg.scenes) * len(cfg.dev_seeds))
    bar = None if args.no_progress else tqdm(total=n_jobs, desc="runs", unit="run")
    say = tqdm.write if bar is not None else (lambda m: print(m, flush=True))
    try:
        summary = train_rounds(cfg, Path(args.out), args.resume, say=say, progress=(lambda job: bar.update(1)) if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    print(json.dumps({"model": summary["model"], "dev": summary["rounds"][-1]["dev"]}, indent=1))
    return 0
