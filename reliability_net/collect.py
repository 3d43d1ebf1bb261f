"""Collection rounds of the learned weight: simulate -> run (features.csv) -> observations.

Every (scene, seed) job simulates its sequence with depth maps (cached by scene, seed, duration
and scale, so a rerun or the next round reuses it), runs the C++ pipeline with
``stream.features_csv`` and the round's weight (round 1 the hand-made one, later rounds the
model the previous round exported: the evidence depends on the weights in use), and keeps the
observations with their true errors as an .npz beside the run (features.csv is kept, so that
another truth, reliability_net.dataset.Truth, needs no new run). Jobs run on an executor of
hybrid_vio/jobs (a local process pool unless one is given: Ray on a cluster too); each job's
simulate and run are hybrid_vio.jobs' own, cached by their key (docs/evaluation.md).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.jobs import Executor, RunJob, SimJob, make_executor, run_job, simulate_job
from hybrid_vio.jobs.cache import digest_of
from hybrid_vio.jobs.tasks import run_key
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


def run_settings(model: Path | None) -> list[str]:
    """--set lines of a collection run: features.csv, and the learned weight where a model is given."""
    sets = ["stream.features_csv=true"]
    if model is not None:
        sets += ["estimator.weight_mode=learned", f"inference.reliability_model={model}"]
    return [arg for s in sets for arg in ("--set", s)]


def _sim_job(job: Job, sim_cache: Path) -> SimJob:
    # With depth maps: the truth of an observation is the depth along its ray.
    return SimJob(job.scene, job.seed, job.duration_s, job.scale, depth=True, out=sim_cache / job.name)


def collect_one(job: Job, sim_cache: Path, round_dir: Path, model: Path | None, truth: Truth = FIRST_RAY) -> Observations:
    # The truth is part of the cached file's name (the same run, another error).
    cached = round_dir / "observations" / f"{job.name}{truth.tag()}.npz"
    seq = Path(simulate_job(_sim_job(job, sim_cache)).seq)
    config = REPO / "configs" / "runtime" / f"{job.scene}.yaml"
    run = RunJob(seq, config, round_dir / "runs" / job.name, tuple(run_settings(model)), must_write=("features.csv",))
    digest = digest_of(run_key(run))
    stamp = cached.with_name(cached.name + ".run")  # the digest of the run the observations are of
    if cached.exists() and not stamp.exists():  # from before the cache: kept, from now on under this key
        stamp.write_text(digest + "\n")
    if cached.exists() and stamp.read_text().strip() == digest:
        with np.load(cached) as z:
            return Observations(**{k: z[k] for k in z.files})
    run_job(run, adopt=True)  # a run folder from before the cache is kept, as then
    obs = observations_of_run(run.out, seq, truth)
    # Stamp first, the old .npz gone: an interruption leaves no .npz under a wrong stamp.
    cached.unlink(missing_ok=True)
    cached.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(digest + "\n")
    _save(cached, obs)
    return obs


def _save(path: Path, obs: Observations) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **dataclasses.asdict(obs))


def collect(
    jobs: list[Job],
    sim_cache: Path,
    round_dir: Path,
    model: Path | None,
    workers: int,
    progress=None,
    truth: Truth = FIRST_RAY,
    executor: Executor | None = None,
) -> dict[Job, Observations]:
    """All jobs' observations, in job order; `progress(job)` after each. The jobs run on
    ``executor`` (default: a local pool of ``workers`` processes)."""
    fn = functools.partial(collect_one, sim_cache=sim_cache, round_dir=round_dir, model=model, truth=truth)
    out: dict[Job, Observations] = {}
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(make_executor("local", max(1, workers)))
        for job, obs in executor.map(fn, jobs):
            out[job] = obs
            if progress is not None:
                progress(job)
    return out
