"""Collection rounds of the learned weight: simulate -> run (features.csv) -> observations.

Every (scene, seed) job simulates its sequence with depth maps (cached by scene, seed, duration
and scale, so a rerun or the next round reuses it), runs the C++ pipeline with
``stream.features_csv`` and the round's weight (round 1 the hand-made one, later rounds the
model the previous round exported: the evidence depends on the weights in use), and keeps the
observations with their true errors as an .npz beside the run (features.csv is kept, so that
another truth, reliability_net.dataset.Truth, needs no new run). Jobs run in a local process
pool (each job is itself a child process of `python -m hybrid_vio.cli.main`).
"""

from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import RuntimeFailure
from reliability_net.dataset import FIRST_RAY, Observations, Truth, observations_of_run

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Job:
    scene: str
    seed: int
    duration_s: float
    scale: float

    @property
    def name(self) -> str:
        return f"{self.scene}_s{self.seed}_{self.duration_s:g}s_x{self.scale:g}"


def _cli(args: list[str], what: str, must_write: Path | None = None) -> None:
    cmd = [sys.executable, "-m", "hybrid_vio.cli.main", *args]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    # Exit 5 (a run judged failed) still wrote its features; what it must write is checked.
    if proc.returncode not in (0, 5) or (must_write is not None and not must_write.exists()):
        tail = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
        raise RuntimeFailure(f"{what} failed (exit {proc.returncode}): {tail}")


def simulate(job: Job, sim_cache: Path) -> Path:
    seq = sim_cache / job.name
    if not (seq / "mav0" / "state_groundtruth_estimate0" / "data.csv").exists():
        _cli(
            [
                "simulate",
                "--scene",
                job.scene,
                "--seed",
                str(job.seed),
                "--duration",
                str(job.duration_s),
                "--scale",
                str(job.scale),
                "--out",
                str(seq),
                "--overwrite",
            ],
            f"simulating {job.name}",
        )
    return seq


def run_settings(model: Path | None) -> list[str]:
    """--set lines of a collection run: features.csv, and the learned weight where a model is given."""
    sets = ["stream.features_csv=true"]
    if model is not None:
        sets += ["estimator.weight_mode=learned", f"inference.reliability_model={model}"]
    return [arg for s in sets for arg in ("--set", s)]


def collect_one(job: Job, sim_cache: Path, round_dir: Path, model: Path | None, truth: Truth = FIRST_RAY) -> Observations:
    # The truth is part of the cached file's name (the same run, another error).
    cached = round_dir / "observations" / f"{job.name}{truth.tag()}.npz"
    if cached.exists():
        with np.load(cached) as z:
            return Observations(**{k: z[k] for k in z.files})
    seq = simulate(job, sim_cache)
    run = round_dir / "runs" / job.name
    if (run / "features.csv").exists():  # kept from a run with another truth
        obs = observations_of_run(run, seq, truth)
        _save(cached, obs)
        return obs
    _cli(
        [
            "run",
            "--seq",
            str(seq),
            "--config",
            str(REPO / "configs" / "runtime" / f"{job.scene}.yaml"),
            "--out",
            str(run),
            "--overwrite",
            *run_settings(model),
        ],
        f"running {job.name}",
        run / "features.csv",
    )
    obs = observations_of_run(run, seq, truth)
    _save(cached, obs)
    return obs


def _save(path: Path, obs: Observations) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{k: getattr(obs, k) for k in ("evidence", "err2_px2", "n_axes", "weight", "t_ns", "track_id")})


def collect(
    jobs: list[Job], sim_cache: Path, round_dir: Path, model: Path | None, workers: int, progress=None, truth: Truth = FIRST_RAY
) -> dict[Job, Observations]:
    """All jobs' observations, in job order; `progress(job)` after each."""
    out: dict[Job, Observations] = {}
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = {job: pool.submit(collect_one, job, sim_cache, round_dir, model, truth) for job in jobs}
        for job, fut in futures.items():
            out[job] = fut.result()
            if progress is not None:
                progress(job)
    return out
