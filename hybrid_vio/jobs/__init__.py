"""Jobs of the benches and collection rounds (simulate -> run), the executors that run many
of them (a local process pool or Ray, one interface) and the cache that skips a job whose
inputs did not change. docs/evaluation.md, "Running many jobs"."""

from hybrid_vio.jobs.executor import BACKENDS, Executor, add_executor_args, make_executor
from hybrid_vio.jobs.tasks import RunJob, RunResult, SimJob, SimResult, run_job, simulate_job

__all__ = [
    "BACKENDS",
    "Executor",
    "RunJob",
    "RunResult",
    "SimJob",
    "SimResult",
    "add_executor_args",
    "make_executor",
    "run_job",
    "simulate_job",
]
