"""The two jobs every bench and collection round is made of: simulate a sequence, run the
pipeline on it. Each is a plain function of a frozen job dataclass returning a frozen result
dataclass, so that any executor (hybrid_vio/jobs/executor.py) can ship it to a process or a
Ray worker. Each runs its command as a child process (`python -m hybrid_vio.cli.main`, this
tree's code) and stores its result in the output folder's record (hybrid_vio/jobs/cache.py).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hybrid_vio.errors import RuntimeFailure
from hybrid_vio.jobs.cache import (
    REPO,
    cached_result,
    config_fingerprint,
    read_record,
    runtime_binary_sha256,
    scene_fingerprint,
    sequence_digest,
    write_record,
)

RUN_EXIT_OK = (0, 5)  # exit 5: a run judged failed still wrote its run.json (and features)
DURATION_MATCH_S = 0.5  # a legacy sequence's sim.json duration against the job's


@dataclass(frozen=True)
class SimJob:
    """`hvio simulate` of ``scene`` into ``out`` (kept while its key is unchanged)."""

    scene: str
    seed: int
    duration_s: float
    scale: float
    depth: bool
    out: Path


@dataclass(frozen=True)
class SimResult:
    seq: str
    frames: int
    duration_s: float
    wall_s: float  # 0 where the sequence was adopted from before the cache
    adopted: bool = False
    from_cache: bool = False


@dataclass(frozen=True)
class RunJob:
    """`hvio run` of ``seq`` with ``config`` into ``out``. ``args`` are further hvio run flags
    (``--set section.key=value`` pairs among them); ``must_write`` the files, relative to
    ``out``, without which the job failed."""

    seq: Path
    config: Path
    out: Path
    args: tuple[str, ...] = ()
    mcap: bool = False
    must_write: tuple[str, ...] = ()


@dataclass(frozen=True)
class RunResult:
    out: str
    exit_code: int
    status: str  # run.json's status, "" without run.json
    wall_s: float  # end to end, as a user starts it
    cpu_s: float  # user + system of the child process
    peak_rss_mb: float
    stderr_tail: str
    adopted: bool = False
    from_cache: bool = False

    def run_json(self) -> dict[str, Any]:
        """The run's run.json (read from the run folder)."""
        return json.loads((Path(self.out) / "run.json").read_text(encoding="utf-8"))


@dataclass(frozen=True)
class _Child:
    exit_code: int
    wall_s: float
    cpu_s: float
    peak_rss_mb: float
    stderr_tail: str


def _hvio(args: list[str]) -> _Child:
    """`python -m hybrid_vio.cli.main ARGS` from the repository root, measured alone (wait4:
    its own CPU and peak RSS). stderr goes to a file: a full pipe would block the child."""
    import subprocess

    cmd = [sys.executable, "-m", "hybrid_vio.cli.main", *args]
    with tempfile.TemporaryFile(mode="w+", encoding="utf-8", errors="replace") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall_s = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        tail = err.read()[-2000:]
    return _Child(proc.returncode, wall_s, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024, tail)


def _last_line(text: str, exit_code: int) -> str:
    return (text.strip().splitlines() or [f"exit {exit_code}"])[-1]


def sim_key(job: SimJob) -> dict[str, Any]:
    from hybrid_vio import __version__

    return {
        "job": "simulate",
        "scene": job.scene,
        "seed": job.seed,
        "duration_s": float(job.duration_s),
        "scale": float(job.scale),
        "depth": job.depth,
        "scene_file": scene_fingerprint(job.scene),
        "hybrid_vio": __version__,
    }


def _complete_sequence(seq: Path) -> dict[str, Any] | None:
    """sim.json of a sequence that `hvio simulate` finished (it writes sim.json last), else None."""
    if not (seq / "mav0" / "state_groundtruth_estimate0" / "data.csv").is_file():
        return None
    try:
        return json.loads((seq / "sim.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _adoptable(job: SimJob, summary: dict[str, Any]) -> bool:
    """A sequence simulated before the cache existed whose sim.json says it is this job's
    (scene, seed, depth maps, duration; the scale is in the folder's name only)."""
    return (
        summary.get("scene") == Path(job.scene).stem
        and summary.get("seed") == job.seed
        and summary.get("depth_maps") == job.depth
        and abs(float(summary.get("duration_s", -1.0)) - job.duration_s) <= DURATION_MATCH_S
    )


def simulate_job(job: SimJob) -> SimResult:
    """The job's sequence: stored, adopted (made before the cache) or simulated now."""
    key = sim_key(job)
    hit = cached_result(job.out, key, SimResult)
    if hit is not None:
        return hit
    summary = _complete_sequence(job.out)
    if summary is not None and read_record(job.out) is None and _adoptable(job, summary):
        result = SimResult(str(job.out), int(summary.get("frames", 0)), float(summary["duration_s"]), 0.0, adopted=True)
        write_record(job.out, key, result)
        return result
    args = ["simulate", "--scene", job.scene, "--seed", str(job.seed), "--duration", str(job.duration_s)]
    args += ["--scale", str(job.scale), "--out", str(job.out), "--overwrite", "--quiet"]
    child = _hvio(args + ([] if job.depth else ["--no-depth"]))
    summary = _complete_sequence(job.out)
    if child.exit_code != 0 or summary is None:
        raise RuntimeFailure(f"hvio {' '.join(args)} failed (exit {child.exit_code}): {_last_line(child.stderr_tail, child.exit_code)}")
    result = SimResult(str(job.out), int(summary["frames"]), float(summary["duration_s"]), child.wall_s)
    write_record(job.out, key, result)
    return result


def _overrides(args: tuple[str, ...]) -> list[str]:
    """The section.key=value of every ``--set`` in hvio run arguments."""
    sets = [b for a, b in zip(args, args[1:]) if a == "--set"]
    return sets + [a.split("=", 1)[1] for a in args if a.startswith("--set=")]


def run_key(job: RunJob) -> dict[str, Any]:
    return {
        "job": "run",
        "sequence": sequence_digest(job.seq),
        "config": config_fingerprint(job.config, _overrides(job.args)),
        "args": list(job.args),
        "mcap": job.mcap,
        "runtime_sha256": runtime_binary_sha256(),
    }


def _adopted_run(job: RunJob, key: dict[str, Any]) -> RunResult | None:
    """A run folder written before the cache (run.json and ``must_write``, no record), stored
    under ``key`` as it is; its process figures were not kept (NaN)."""
    if read_record(job.out) is not None or any(not (job.out / name).exists() for name in job.must_write):
        return None
    try:
        status = json.loads((job.out / "run.json").read_text(encoding="utf-8"))["status"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    nan = float("nan")
    result = RunResult(str(job.out), 5 if status == "failed" else 0, status, nan, nan, nan, "", adopted=True)
    write_record(job.out, key, result)
    return result


def run_job(job: RunJob, fresh: bool = False, adopt: bool = False) -> RunResult:
    """`hvio run` of the job, or its stored result while its key is unchanged (``fresh``:
    run it all the same, e.g. to measure it again; ``adopt``: a run folder from before the
    cache is kept). A run that exited 0 or 5 and wrote ``must_write`` is stored; one that
    did not write ``must_write`` raises RuntimeFailure naming the command."""
    key = run_key(job)
    hit = None if fresh else cached_result(job.out, key, RunResult)
    if hit is None and adopt and not fresh:
        hit = _adopted_run(job, key)
    if hit is not None:
        return hit
    args = ["run", "--seq", str(job.seq), "--config", str(job.config), "--out", str(job.out), "--overwrite"]
    args += ([] if job.mcap else ["--no-mcap"]) + list(job.args)
    child = _hvio(args)
    missing = [name for name in job.must_write if not (job.out / name).exists()]
    if missing:
        why = _last_line(child.stderr_tail, child.exit_code)
        raise RuntimeFailure(f"hvio {' '.join(args)} wrote no {', '.join(missing)} (exit {child.exit_code}): {why}")
    try:
        status = json.loads((job.out / "run.json").read_text(encoding="utf-8")).get("status", "")
    except (OSError, ValueError):
        status = ""
    result = RunResult(str(job.out), child.exit_code, status, child.wall_s, child.cpu_s, child.peak_rss_mb, child.stderr_tail)
    if child.exit_code in RUN_EXIT_OK and status:
        write_record(job.out, key, result)
    return result


__all__ = ["RunJob", "RunResult", "SimJob", "SimResult", "run_job", "run_key", "sim_key", "simulate_job"]
