"""Where jobs run: a local process pool (the default) or a Ray cluster.

A job (:class:`Job`) is any picklable piece of work with a result: a scheduled match
(:class:`~tournaments.competitions.schedule.MatchTask`, whose result is its
:class:`~tournaments.results.records.MatchRecord`) or a learning run of an experiment
(:class:`~tournaments.competitions.experiments.TrainingJob`). Both executors take the jobs and yield each
result as soon as its job finishes, in whatever order they finish; the caller (the driver) alone writes
them down. A job that raises yields what its :meth:`Job.failed` makes of the traceback, and the others
go on.

Each match builds its players afresh from their specs (:func:`tournaments.play.match.play_match`), and
each learning run its learner, so nothing a player learns in one job reaches another, and a result does
not depend on which worker ran it or what it ran before.
"""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
import threading
import time
import traceback
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import suppress
from multiprocessing import get_context
from multiprocessing.connection import Connection
from typing import Protocol, TypeVar

from arena.core.errors import UserError

BACKENDS = ("local", "ray")

ResultT = TypeVar("ResultT")
ResultT_co = TypeVar("ResultT_co", covariant=True)


class BackendError(UserError):
    """A backend that cannot run: unknown, not installed, or a Ray cluster that cannot be reached."""


class Job(Protocol[ResultT_co]):
    """A piece of work for a worker: picklable, of a class its workers can import, and deterministic in
    its fields (a result must not depend on the worker that runs it)."""

    def run(self) -> ResultT_co:
        """Do the work (in a worker) and return its result."""

    def failed(self, error: str, wall_s: float) -> ResultT_co:
        """The result of a run that did not finish: ``error`` is its traceback (or how its worker
        died), ``wall_s`` how long it ran."""


def run_job(job: Job[ResultT]) -> ResultT:
    """Run one job (in a worker); an exception becomes ``job.failed`` with the traceback."""
    started = time.perf_counter()
    try:
        return job.run()
    except Exception:
        return job.failed(traceback.format_exc(), time.perf_counter() - started)


class Executor(Protocol):
    """Runs jobs and yields their results as they finish."""

    def run(self, jobs: Sequence[Job[ResultT]]) -> Iterator[ResultT]: ...


def _preload(jobs: Sequence[Job[object]]) -> list[str]:
    """What the fork server imports once so that no worker imports it again: the modules of the jobs'
    classes with their libraries (the game code, numpy, scipy, the emulator) and, when the driver was
    run by name (``arena ...`` runs ``arena.cli.app``), every module of its package it has imported
    (each worker still re-runs the main module's own lines, as any spawned process does, but imports
    nothing)."""
    modules = list(dict.fromkeys(type(job).__module__ for job in jobs))
    main = getattr(sys.modules["__main__"], "__spec__", None)
    if main is None:
        return modules
    package = main.name.partition(".")[0]
    return [*modules, *(name for name in list(sys.modules) if name.partition(".")[0] == package and name != main.name)]


def _start_worker(lifeline: Connection) -> None:
    """Set up a pool worker: one thread each (K workers on K cores: a player built on torch must not
    start a thread per core in every worker; Ray does the same), and exit as soon as the driver is
    gone, even killed by SIGKILL, instead of running jobs nobody will store."""
    os.environ["OMP_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    threading.Thread(target=_exit_with_driver, args=(lifeline,), daemon=True).start()


def _exit_with_driver(lifeline: Connection) -> None:
    # Only the driver holds the other end of the pipe, so reading it ends when the driver does.
    with suppress(EOFError):
        lifeline.recv()
    os._exit(1)


class LocalExecutor:
    """A pool of ``workers`` processes on this machine, forked from a fresh server process that
    imported the jobs' code once (no threads or state of this process reach them); with one worker,
    the jobs run in this process, one after the other (no pool to start, a debugger works)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def run(self, jobs: Sequence[Job[ResultT]]) -> Iterator[ResultT]:
        workers = min(self.workers, len(jobs))
        if workers <= 1:
            yield from map(run_job, jobs)
            return
        context = get_context("forkserver")
        context.set_forkserver_preload(_preload(jobs))
        lifeline, driver_end = context.Pipe(duplex=False)
        with lifeline, driver_end, ProcessPoolExecutor(workers, context, _start_worker, (lifeline,)) as pool:
            pending: set[Future[ResultT]] = {pool.submit(run_job, job) for job in jobs}
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        yield future.result()
            finally:
                for future in pending:
                    future.cancel()


class RayExecutor:
    """Each job a Ray task (one CPU each) on the cluster at ``address``, or on a local Ray started
    with ``workers`` CPUs when no address is given and Ray is not running yet. The cluster's workers
    must be able to import this project (install it there, as here)."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers, self.address = workers, address

    def run(self, jobs: Sequence[Job[ResultT]]) -> Iterator[ResultT]:
        if not jobs:
            return
        import ray

        started_here = not ray.is_initialized()
        if started_here:
            try:
                if self.address is None:
                    ray.init(
                        num_cpus=self.workers, include_dashboard=False, log_to_driver=False, logging_level="WARNING"
                    )
                else:
                    ray.init(address=self.address, log_to_driver=False, logging_level="WARNING")
            except (ConnectionError, RuntimeError, ValueError) as error:
                raise BackendError(
                    f"cannot start or reach Ray at {self.address or 'a local cluster'}: {error}"
                ) from error
        try:
            remote_run = ray.remote(num_cpus=1)(run_job)
            pending = {remote_run.remote(job): job for job in jobs}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                job = pending.pop(done[0])
                try:
                    result = ray.get(done[0])
                except ray.exceptions.RayError as error:  # the worker itself died (run_job() catches the rest)
                    result = job.failed(f"{type(error).__name__}: {error}", 0.0)
                yield result
        finally:
            if started_here:
                ray.shutdown()


def check_ray_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail in seconds on an address no Ray head listens at: ``ray.init`` retries one for minutes.
    ``auto`` (a cluster this machine already belongs to) is left to Ray."""
    if address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise BackendError(f"--address must be HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise BackendError(f"cannot reach Ray at {address}: {error}") from error


def make_executor(backend: str, workers: int, address: str | None = None) -> Executor:
    """The executor for ``--backend``; ``address`` only means something to Ray, and is checked here."""
    if backend == "local":
        if address is not None:
            raise BackendError("--address is for --backend ray")
        return LocalExecutor(workers)
    if backend == "ray":
        if importlib.util.find_spec("ray") is None:
            raise BackendError("the ray backend needs Ray: pip install 'mprl-arena[ray]'")
        if address is not None:
            check_ray_address(address)
        return RayExecutor(workers, address)
    raise BackendError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
