"""`hvio train reliability`: collection rounds, training and export of the shipped model.

Round 1 collects with the hand-made weight; round r > 1 with the model round r - 1 exported
(the evidence - reprojection history, which tracks survive - depends on the weights in use).
Each round adds its training observations to one torchrl replay buffer (reliability_net/
train.py ObservationReplay, memory-mapped in DIR/replay) and trains a fresh net on everything
in it, sets the weight's scale from round 1's hand-made weights (calibrate_weight_scale) and
exports it; the last round's model is the result. Everything a round makes stays in DIR/round_<r>/, so
`--resume` redoes only what is missing (a job's .npz, a round's model).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from hybrid_vio.jobs import make_executor
from reliability_net.collect import Job, collect
from reliability_net.config import ReliabilityTrainConfig
from reliability_net.dataset import Observations
from reliability_net.model import ReliabilityNet
from reliability_net.train import (
    ObservationReplay,
    calibrate_weight_scale,
    calibration_bins,
    evaluate_nll,
    fit,
    learned_weight,
    plot_calibration,
    predicted_sigma_px,
    spearman,
)


def _jobs(cfg: ReliabilityTrainConfig, scenes: list[str], seeds: list[int]) -> list[Job]:
    return [Job(scene, seed, cfg.duration_s, cfg.scale) for scene in scenes for seed in seeds]


def dev_metrics(model: ReliabilityNet, dev: dict[Job, Observations], handmade: dict[Job, Observations], nu: float) -> dict:
    """Per dev scene: Spearman rho of the weight against the true error (|e| per axis) for the
    learned net and for the hand-made weight (round 1's runs), and the learned NLL."""
    out = {}
    for scene in sorted({j.scene for j in dev}):
        obs = Observations.concatenate([o for j, o in dev.items() if j.scene == scene])
        hm = Observations.concatenate([o for j, o in handmade.items() if j.scene == scene])
        out[scene] = {
            "n": len(obs),
            "val_nll": evaluate_nll(model, obs, nu),
            "spearman_learned": spearman(learned_weight(model, obs.evidence), np.sqrt(obs.err2_px2)),
            "spearman_handmade": spearman(hm.weight, np.sqrt(hm.err2_px2)),
            "median_error_px": float(np.median(np.sqrt(obs.err2_px2))),
            "median_weight_learned": float(np.median(learned_weight(model, obs.evidence))),
            "median_weight_handmade": float(np.median(hm.weight)),
        }
    return out


def _train_round(
    cfg, rdir: Path, replay: ObservationReplay, dev_obs: Observations, handmade: list[Observations], resume: bool, say
) -> ReliabilityNet:
    o = cfg.train
    state = rdir / "state.pt"
    if resume and state.exists():
        model = ReliabilityNet(hidden=o.hidden, w_min=o.w_min, sigma_ref_px=o.sigma_ref_px)
        model.load_state_dict(torch.load(state, map_location="cpu", weights_only=True))
        model.sigma_ref_px = float(torch.exp(0.5 * model.log_var_ref))
        say(f"[train] {rdir.name}: kept the trained net of an earlier run ({state})")
        return model.eval()
    model, log = fit(
        replay,
        dev_obs,
        o,
        progress=lambda r: say(f"[train] {rdir.name} epoch {r['epoch']:3d}: train NLL {r['train_nll']:.4f}  dev NLL {r['val_nll']:.4f}"),
    )
    if o.scale_to_handmade:
        say(
            f"[train] {rdir.name}: sigma_ref {calibrate_weight_scale(model, handmade):.3f} px "
            "(each training run's typical observation gets the hand-made weight's typical value)"
        )
    torch.save(model.state_dict(), state)
    (rdir / "epochs.json").write_text(json.dumps(log, indent=1))
    return model


def train_rounds(cfg: ReliabilityTrainConfig, out: Path, resume: bool, say=print, progress=None) -> dict:
    from export.reliability import export_reliability_net

    out.mkdir(parents=True, exist_ok=True)
    sim_cache = Path(cfg.sim_cache).resolve()
    train_jobs, dev_jobs = _jobs(cfg, cfg.scenes, cfg.train_seeds), _jobs(cfg, cfg.dev_scenes or cfg.scenes, cfg.dev_seeds)
    trained_on = {
        "simulator": "hybrid_vio.sim",
        "scenes": cfg.scenes,
        "train_seeds": cfg.train_seeds,
        "duration_s": cfg.duration_s,
        "scale": cfg.scale,
        "rounds": cfg.rounds,
        "truth_kind": cfg.truth_kind,
        "truth_window_frames": cfg.truth_window_frames,
        "scene_repeats": cfg.scene_repeats,
    }
    o = cfg.train
    scale = "handmade" if o.scale_to_handmade else "fixed"
    shutil.rmtree(out / "replay", ignore_errors=True)  # rebuilt from the rounds' cached observations
    replay = ObservationReplay(o.replay_capacity, o.priority_alpha, o.batch_size, o.seed, out / "replay")
    seen: list[Observations] = []
    handmade_dev: dict[Job, Observations] = {}
    handmade_train: list[Observations] = []
    rounds_log, model_path = [], None
    with make_executor(cfg.executor, max(1, cfg.workers), cfg.address or None) as executor:
        for r in range(1, cfg.rounds + 1):
            rdir = out / f"round_{r}"
            weight = "hand-made" if model_path is None else str(model_path)
            say(f"[train] round {r}: collecting {len(train_jobs)} training + {len(dev_jobs)} dev runs with {weight}")
            tr = collect(train_jobs, sim_cache, rdir, model_path, cfg.workers, progress, cfg.truth, executor)
            dev = collect(dev_jobs, sim_cache, rdir, model_path, cfg.workers, progress, cfg.truth, executor)
            if r == 1:
                handmade_dev, handmade_train = dev, list(tr.values())
            added = Observations.concatenate(list(tr.values()))
            seen.append(added)
            for job, obs in tr.items():
                for _ in range(cfg.scene_repeats.get(job.scene, 1)):
                    replay.add(obs)
            dev_obs = Observations.concatenate(list(dev.values()))
            say(f"[train] round {r}: {len(added)} observations added, {len(replay)} in the replay buffer; dev {len(dev_obs)}")
            model = _train_round(cfg, rdir, replay, dev_obs, handmade_train, resume, say)
            model_path = rdir / "reliability.onnx"
            export_reliability_net(model, model_path, f"{cfg.model_version}-round{r}", trained_on=trained_on, weight_scale=scale)
            metrics = dev_metrics(model, dev, handmade_dev, cfg.train.nu)
            rounds_log.append(
                {
                    "round": r,
                    "collected_with": weight,
                    "observations_added": len(added),
                    "observations_total": len(replay),
                    "sigma_ref_px": model.sigma_ref_px,
                    "median_error_px_added": float(np.median(np.sqrt(added.err2_px2))),
                    "dev": metrics,
                }
            )
            say(
                f"[train] round {r} dev: " + json.dumps({s: {k: round(v, 3) for k, v in m.items() if k != "n"} for s, m in metrics.items()})
            )
    export_reliability_net(model, out / "reliability.onnx", cfg.model_version, trained_on=trained_on, weight_scale=scale)
    torch.save(model.state_dict(), out / "reliability.pt")
    train_obs = Observations.concatenate(seen)
    bins = {
        "train": calibration_bins(predicted_sigma_px(model, train_obs.evidence), train_obs.err2_px2),
        "dev": calibration_bins(predicted_sigma_px(model, dev_obs.evidence), dev_obs.err2_px2),
    }
    plot_calibration(bins, out / "calibration.png")
    summary = {"config": asdict(cfg), "rounds": rounds_log, "calibration": bins, "model": str(out / "reliability.onnx")}
    (out / "train_log.json").write_text(json.dumps(summary, indent=1))
    return summary
