"""One interface that runs many independent jobs: a local process pool, or Ray tasks.

    with make_executor("local", workers=2) as ex:          # no cluster, nothing to start
        for job, result in ex.map(simulate_job, jobs): ...
    with make_executor("ray", workers=2) as ex:            # a one-node Ray started here
    with make_executor("ray", address="ray://head:10001"):  # a running Ray cluster

``fn`` must be a module-level function (both backends pickle it by reference) of one job
dataclass; results come back in job order. A job that raises stops the map with its error
(Ray re-raises the task's own exception class). On a cluster every node needs this checkout
and its build at the same path, and the job folders on storage that every node sees: a job
reads and writes paths, never ships files.
"""

from __future__ import annotations

import abc
import collections
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from hybrid_vio.errors import RuntimeFailure, UsageError
from hybrid_vio.jobs.cache import REPO

J = TypeVar("J")
R = TypeVar("R")
BACKENDS = ("local", "ray")
START_ATTEMPTS = 2  # a one-node Ray's start-up, tried again once


class Executor(abc.ABC):
    """Runs ``fn(job)`` for every job; ``close`` (or the ``with`` block's end) frees the workers."""

    backend: str = ""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise UsageError(f"workers {workers} must be >= 1")
        self.workers = workers

    @abc.abstractmethod
    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[J, R]]:
        """(job, fn(job)) in job order, each as soon as it and those before it are done."""

    @abc.abstractmethod
    def close(self) -> None:
        """Frees the workers (waits for jobs already running)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LocalExecutor(Executor):
    """A pool of ``workers`` processes on this machine (spawned: no state forked from a parent
    that may hold threads, e.g. torch's)."""

    backend = "local"

    def __init__(self, workers: int = 1) -> None:
        super().__init__(workers)
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[J, R]]:
        futures = [(job, self._pool.submit(fn, job)) for job in jobs]
        try:
            for job, future in futures:
                yield job, future.result()
        finally:
            for _, future in futures:
                future.cancel()  # jobs not started yet, after an error or an abandoned map

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor(Executor):
    """Ray tasks of one CPU each. Without ``address`` a one-node Ray with ``workers`` CPUs is
    started here (and stopped by ``close``); with one, the cluster there runs them, at most
    ``workers`` at a time."""

    backend = "ray"

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        super().__init__(workers)
        try:
            import ray
        except ImportError:
            raise RuntimeFailure("the ray executor needs the ray package (requirements/lock.txt); pip install ray") from None
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            self._init(address)

    def _init(self, address: str | None) -> None:
        # Workers import this tree's code, as the local pool's processes do.
        path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
        options = {"runtime_env": {"env_vars": {"PYTHONPATH": path}}, "logging_level": "WARNING"}
        if address:
            options["address"] = address
        else:
            options.update(num_cpus=self.workers, include_dashboard=False)
        where = f"the Ray cluster at {address}" if address else f"a one-node Ray ({self.workers} CPUs)"
        # Ray gives its own processes 30 s to register: a fully loaded machine can miss that
        # once, so a one-node start is tried twice.
        for _ in range(1 if address else START_ATTEMPTS):
            try:
                self._ray.init(**options)
                return
            except Exception as exc:  # Ray raises bare Exception and ConnectionError kinds
                self._ray.shutdown()
                error = exc
        raise RuntimeFailure(f"{where} did not start: {error} (--executor local needs no start-up)")

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[J, R]]:
        task = self._ray.remote(num_cpus=1, max_retries=0)(_apply)
        queue = collections.deque(jobs)
        in_flight: collections.deque[tuple[J, Any]] = collections.deque()
        try:
            while queue or in_flight:
                while queue and len(in_flight) < self.workers:  # at most `workers` tasks queued on the cluster
                    job = queue.popleft()
                    in_flight.append((job, task.remote(fn, job)))
                job, ref = in_flight.popleft()
                yield job, self._ray.get(ref)
        finally:
            for _, ref in in_flight:
                self._ray.cancel(ref)

    def close(self) -> None:
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()


def _apply(fn: Callable[[J], R], job: J) -> R:
    # Ray makes tasks of functions only: a functools.partial travels as an argument.
    return fn(job)


def make_executor(backend: str = "local", workers: int = 1, address: str | None = None) -> Executor:
    """The executor of ``backend`` ('local' or 'ray'); ``address`` only for 'ray'."""
    if backend == "local":
        if address:
            raise UsageError(f"--address {address} needs --executor ray (the local executor runs on this machine)")
        return LocalExecutor(workers)
    if backend == "ray":
        return RayExecutor(workers, address)
    raise UsageError(f"executor '{backend}' is not one of {', '.join(BACKENDS)}")


def add_executor_args(p, default_workers: int = 1) -> None:
    """--executor, --workers, --address on a command's parser."""
    p.add_argument("--executor", choices=BACKENDS, default="local", help="local: a process pool here; ray: Ray tasks")
    p.add_argument("--workers", type=int, default=default_workers, help=f"jobs at a time (default {default_workers})")
    p.add_argument("--address", default=None, help="Ray cluster address (--executor ray; default: a one-node Ray started here)")


__all__ = ["BACKENDS", "Executor", "LocalExecutor", "RayExecutor", "add_executor_args", "make_executor"]
