"""hybrid_vio.jobs: real simulate and run jobs through the local pool and a one-node Ray, the
cache that keeps a job whose key is unchanged and reruns one whose config changed, and the
errors of a bad executor or job."""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import json
import shutil
from pathlib import Path

import pytest

from hybrid_vio.errors import InputError, RuntimeFailure, UsageError
from hybrid_vio.jobs import RunJob, RunResult, SimJob, make_executor, run_job, simulate_job
from hybrid_vio.jobs.cache import RECORD, config_fingerprint, digest_of, read_record
from hybrid_vio.jobs.tasks import _adoptable, sim_key

REPO = Path(__file__).resolve().parents[1]
# 6 frames at a tenth of the resolution: the simulator's start-up is most of its cost. With
# depth maps, so that a collection round can use it too.
TINY = dict(scene="tank_survey", seed=1, duration_s=0.3, scale=0.1, depth=True)
CHEAP_RUN = ("--set", "census.enabled=false", "--set", "loop.enabled=false")


@pytest.fixture(scope="module")
def tiny_seq(tmp_path_factory) -> tuple[SimJob, object]:
    """The tiny sequence, simulated by a real job on the local pool."""
    # Named as reliability_net/collect.py names its sequences.
    job = SimJob(**TINY, out=tmp_path_factory.mktemp("jobs") / "tank_survey_s1_0.3s_x0.1")
    with make_executor("local", workers=1) as ex:
        [(done, result)] = list(ex.map(simulate_job, [job]))
    assert done == job
    return job, result


def _overlay(path: Path, huber_k: float) -> Path:
    path.write_text(f"base: {REPO / 'configs' / 'runtime' / 'tank_survey.yaml'}\nestimator:\n  huber_k: {huber_k}\n")
    return path


def test_local_pool_simulates_and_a_rerun_is_a_cache_hit(tiny_seq):
    job, first = tiny_seq
    assert not first.from_cache and not first.adopted and first.frames == 6
    assert first.duration_s == pytest.approx(0.3)
    assert read_record(job.out)["digest"] == digest_of(sim_key(job))
    imu = job.out / "mav0" / "imu0" / "data.csv"
    mtime_ns = imu.stat().st_mtime_ns
    again = simulate_job(job)
    assert again.from_cache and again.wall_s == first.wall_s  # the stored result, not a new one
    assert imu.stat().st_mtime_ns == mtime_ns  # nothing was written again


def test_sim_key_changes_with_every_input(tiny_seq):
    job, _ = tiny_seq
    base = digest_of(sim_key(job))
    for change in ({"seed": 2}, {"duration_s": 0.4}, {"scale": 0.2}, {"depth": False}, {"scene": "blackout"}):
        assert digest_of(sim_key(dataclasses.replace(job, **change))) != base, change
    assert digest_of(sim_key(dataclasses.replace(job, out=job.out.parent / "elsewhere"))) == base  # where is no input


def test_run_is_cached_and_reruns_when_the_config_changes(tiny_seq, tmp_path):
    seq = tiny_seq[0].out
    config = _overlay(tmp_path / "variant.yaml", 1.345)
    job = RunJob(seq, config, tmp_path / "run", CHEAP_RUN)
    first = run_job(job)
    assert not first.from_cache and first.exit_code in (0, 5) and first.status in ("ok", "degraded", "failed")
    run_json = job.out / "run.json"
    mtime_ns = run_json.stat().st_mtime_ns

    second = run_job(job)
    assert second.from_cache and second.wall_s == first.wall_s
    assert run_json.stat().st_mtime_ns == mtime_ns

    # The same file name with other content is another key.
    _overlay(config, 1.5)
    third = run_job(job)
    assert not third.from_cache and run_json.stat().st_mtime_ns != mtime_ns
    assert json.loads(run_json.read_text())["config"]["estimator"]["huber_k"] == 1.5
    # A --set override is part of the key too; fresh reruns a job whose key is unchanged.
    assert not run_job(dataclasses.replace(job, args=(*CHEAP_RUN, "--set", "estimator.huber_k=2.0"))).from_cache
    assert not run_job(dataclasses.replace(job, args=(*CHEAP_RUN, "--set", "estimator.huber_k=2.0")), fresh=True).from_cache


def test_config_key_follows_the_bytes_of_the_model_it_loads(tmp_path):
    model = tmp_path / "reliability.onnx"
    model.write_bytes(b"first")
    sets = ["estimator.weight_mode=learned", f"inference.reliability_model={model}"]
    config = REPO / "configs" / "runtime" / "tank_survey.yaml"
    before = config_fingerprint(config, sets)
    model.write_bytes(b"second")
    assert config_fingerprint(config, sets) != before
    assert config_fingerprint(config, sets[:1]) != config_fingerprint(config, [])


def test_a_sequence_from_before_the_cache_is_adopted_only_if_it_is_the_jobs(tiny_seq, tmp_path):
    job, _ = tiny_seq
    legacy = tmp_path / "legacy"
    shutil.copytree(job.out, legacy)
    (legacy / RECORD).unlink()
    imu = legacy / "mav0" / "imu0" / "data.csv"
    mtime_ns = imu.stat().st_mtime_ns
    adopted = simulate_job(dataclasses.replace(job, out=legacy))
    assert adopted.adopted and adopted.frames == 6 and imu.stat().st_mtime_ns == mtime_ns
    assert read_record(legacy) is not None  # kept under the key from now on
    summary = json.loads((legacy / "sim.json").read_text())
    assert _adoptable(job, summary)
    for change in ({"seed": 2}, {"depth": False}, {"duration_s": 5.0}, {"scene": "blackout"}):
        assert not _adoptable(dataclasses.replace(job, **change), summary), change


@pytest.mark.slow  # a spawned worker imports reliability_net (torch) and runs with the census on
def test_a_collection_round_runs_on_the_executor_and_keeps_its_observations(tiny_seq, tmp_path):
    from reliability_net.collect import Job, collect

    seq, _ = tiny_seq
    job = Job(seq.scene, seq.seed, seq.duration_s, seq.scale)
    round_dir = tmp_path / "round_1"
    with make_executor("local", workers=1) as ex:
        first = collect([job], seq.out.parent, round_dir, None, workers=1, executor=ex)
    run = round_dir / "runs" / job.name
    stamp = round_dir / "observations" / f"{job.name}.npz.run"
    assert (run / "features.csv").exists() and stamp.read_text().strip() == read_record(run)["digest"]
    mtime_ns = (run / "run.json").stat().st_mtime_ns
    again = collect([job], seq.out.parent, round_dir, None, workers=1)  # the default local pool
    assert (run / "run.json").stat().st_mtime_ns == mtime_ns
    assert list(again) == [job] and len(again[job].t_ns) == len(first[job].t_ns)
    assert (again[job].err2_px2 == first[job].err2_px2).all()


def test_job_errors_come_back_typed_through_the_pool(tmp_path):
    missing = RunJob(tmp_path / "no_such_seq", REPO / "configs" / "runtime" / "tank_survey.yaml", tmp_path / "run")
    with make_executor("local", workers=1) as ex, pytest.raises(InputError, match="no_such_seq: no such sequence"):
        list(ex.map(run_job, [missing]))
    with pytest.raises(InputError, match="atlantis.yaml: scene file not found"):
        simulate_job(SimJob("atlantis", 1, 1.0, 0.1, False, tmp_path / "x"))


def test_a_run_that_misses_its_output_names_the_command(tiny_seq, tmp_path):
    job = RunJob(
        tiny_seq[0].out, REPO / "configs" / "runtime" / "tank_survey.yaml", tmp_path / "run", CHEAP_RUN, must_write=("features.csv",)
    )
    with pytest.raises(RuntimeFailure, match=r"hvio run --seq .* wrote no features.csv \(exit [05]\)"):
        run_job(job)
    assert read_record(job.out) is None  # a failed job is not stored


@pytest.mark.parametrize(
    ("backend", "workers", "address", "message"),
    [
        ("dask", 1, None, "executor 'dask' is not one of local, ray"),
        ("local", 0, None, "workers 0 must be >= 1"),
        ("local", 1, "ray://head:10001", "--address ray://head:10001 needs --executor ray"),
    ],
)
def test_bad_executor_settings_are_usage_errors(backend, workers, address, message):
    with pytest.raises(UsageError, match=message):
        make_executor(backend, workers, address)


@pytest.mark.slow  # Ray's own start-up: about 10 s on an idle machine
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed (requirements/lock.txt has it)")
def test_ray_runs_the_same_job_functions_in_a_one_node_ray(tiny_seq, tmp_path):
    job, first = tiny_seq
    run = RunJob(job.out, REPO / "configs" / "runtime" / "tank_survey.yaml", tmp_path / "run", CHEAP_RUN)
    with make_executor("ray", workers=1) as ex:
        assert ex.backend == "ray"
        [(_, sim)] = list(ex.map(simulate_job, [job]))
        [(_, res)] = list(ex.map(run_job, [run]))
        [(_, kept), (_, fresh)] = list(ex.map(functools.partial(run_job, fresh=True), [run, dataclasses.replace(run, out=tmp_path / "b")]))
    assert sim.from_cache and sim.wall_s == first.wall_s  # the record the local pool wrote
    assert isinstance(res, RunResult) and not res.from_cache and res.exit_code in (0, 5)
    assert not kept.from_cache and kept.wall_s != res.wall_s and fresh.status == res.status  # partial(fresh=True) as the bench passes it
    assert read_record(run.out)["result"]["wall_s"] == kept.wall_s
    assert run_job(run).from_cache  # what Ray's worker stored is this process's cache hit
