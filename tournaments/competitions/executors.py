"""Where jobs run: a local pool of supervised worker processes (the default) or a Ray cluster
(:mod:`tournaments.competitions.ray_backend`).

A job (:class:`~tournaments.competitions.jobs.Job`) is any picklable piece of work with a result: a scheduled match
(:class:`~tournaments.competitions.schedule.MatchTask`, whose result is its
:class:`~tournaments.results.records.MatchRecord`) or a learning run of an experiment
(:class:`~tournaments.competitions.experiments.TrainingJob`). Both executors take the jobs and yield each
result as soon as its job finishes, in whatever order they finish; the caller (the driver) alone writes
them down. A job that raises yields what its ``failed`` makes of the traceback, and the others
go on.

Failures are of two kinds. A job that raised failed for good: it would fail the same way again. A job whose
worker died under it (``kill -9``, a player's native code that crashed or called ``os._exit``, a lost Ray
node, a node that cannot import the project) failed through no fault of its own: its result is marked
``infrastructure``, the local pool starts a new worker in the dead one's place, Ray tries it
:data:`~tournaments.competitions.ray_backend.RAY_TRIES` times in all first, and a rerun plays it again. A job
over its time limit (its ``limit_s``) is stopped with its worker and failed for good, unless its worker was
held by a signal (SIGSTOP) then: that is an infrastructure failure too. The supervisor's clock leaves out the
time the driver itself was stopped (:mod:`arena.core.clock`).

Each match builds its players afresh from their specs (:func:`tournaments.play.match.play_match`), and
each learning run its learner, so nothing a player learns in one job reaches another, and a result does
not depend on which worker ran it or what it ran before.
"""

from __future__ import annotations

import gc
import importlib.util
import os
import signal
import sys
import threading
import time
import traceback
import warnings
from collections import deque
from collections.abc import Iterator, Sequence
from contextlib import suppress
from multiprocessing import get_context, util
from multiprocessing.connection import Connection, wait
from multiprocessing.context import BaseContext
from multiprocessing.process import BaseProcess
from types import FrameType
from typing import NoReturn, Protocol

from arena.core import clock
from arena.core.processes import PROC
from arena.core.signals import SIGNALS
from tournaments.competitions.jobs import BackendError, Job, ResultT, run_job

BACKENDS = ("local", "ray")
GRACE_S = 5.0  # how long past its limit a job's worker is given before it is stopped from outside
END_NOW = signal.SIGUSR1  # the driver's word to a busy worker that the run is over (interrupted)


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


def _serve(connection: Connection, lifeline: Connection) -> None:
    """A pool worker: one thread (K workers on K cores: a player built on torch must not start a thread per
    core in every worker; Ray does the same), in a process group of its own (a terminal's Ctrl-C and Ctrl-Z
    reach the driver alone; the group, with any process its jobs' players forked, is killed with the worker),
    deaf to SIGINT, SIGTERM and SIGHUP (they are the driver's to handle: it stops the workers, and no match is failed
    by them), gone
    as soon as the driver is, even killed by SIGKILL, instead of running jobs nobody will store; it runs each
    job it is sent and sends back its result. After each job it collects the job's garbage: a player's
    named semaphores (torchrl's replay buffers make some in every DQN, in reference cycles) are unlinked by
    their finalizers when collected, and a worker is killed when the run ends, which runs no finalizers and
    would leave them to the resource tracker, which warns of them as leaked; told to end in the middle of a
    job (:data:`END_NOW`), it unlinks them first (:func:`_end_now`)."""
    os.setpgid(0, 0)  # a process group of its own, which its job's forks join: ended with it (_Worker.stop)
    os.environ["OMP_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    for signum in SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    signal.signal(END_NOW, _end_now)
    threading.Thread(target=_exit_with_driver, args=(lifeline,), daemon=True).start()
    while True:
        try:
            job = connection.recv()
        except (EOFError, OSError):
            return
        result = run_job(job)
        gc.collect()  # the job's players, freed now: their finalizers unlink the named semaphores they made
        try:
            connection.send(result)
        except (EOFError, OSError):
            return
        except Exception:  # a result that cannot be pickled: the job failed
            connection.send(job.failed(traceback.format_exc(), 0.0))


def _end_now(_signum: int, _frame: FrameType | None) -> NoReturn:
    """A worker told to end in the middle of a job: it runs the finalizers a process's exit runs, which
    unlink the named semaphores its job's players made (a DQN's replay buffer, still in use, so not
    collected), and is gone."""
    util._run_finalizers(0)  # what multiprocessing runs at a process's exit, for the finalizers of priority >= 0
    os._exit(1)


def _exit_with_driver(lifeline: Connection) -> None:
    # Only the driver holds the other end of the pipe, so reading it ends when the driver does.
    with suppress(EOFError):
        lifeline.recv()
    os._exit(1)


def _held(pid: int | None) -> bool:
    """Whether process ``pid`` is held by a signal (SIGSTOP, SIGTSTP: its state in ``/proc`` is ``T``), as from
    outside (``kill -STOP``, a debugger): a job held past its limit is not over it of its own doing."""
    try:
        return pid is not None and (PROC / str(pid) / "stat").read_text().rpartition(")")[2].split()[0] == "T"
    except (OSError, IndexError):
        return False


def _exit_cause(code: int | None) -> str:
    """How a worker ended: its exit code, or the signal that killed it."""
    if code is not None and code < 0:
        return f"was killed by {signal.Signals(-code).name}"
    return f"exited with code {code}"


class _Worker:
    """One process of the pool and the job it runs."""

    def __init__(self, context: BaseContext, lifeline: Connection) -> None:
        self.connection, theirs = context.Pipe()
        self.process: BaseProcess = context.Process(target=_serve, args=(theirs, lifeline))  # type: ignore[attr-defined]
        self.process.start()
        theirs.close()
        self.job: Job[object] | None = None
        self.started = 0.0

    def give(self, job: Job[object]) -> None:
        self.job, self.started = job, clock.running()
        self.connection.send(job)

    @property
    def deadline(self) -> float | None:
        """When the job's worker is stopped from outside (its limit and :data:`GRACE_S`), if it has a limit."""
        limit = self.job.limit_s if self.job is not None else None
        return None if limit is None else self.started + limit + GRACE_S

    def outcome(self, now: float, answered: bool) -> tuple[object, bool]:
        """The result of the job, now that its worker ``answered`` (sent a result, or died) or is overdue; and
        whether the worker must be replaced (it is stopped then)."""
        job = self.job
        assert job is not None
        self.job = None
        if self.connection.poll():
            try:
                return self.connection.recv(), False
            except (EOFError, OSError):  # it died without a result
                pass
        if answered:
            self.process.join(GRACE_S)  # its end is on its way; one that closed its pipe but lives on is killed
            self.stop()
            cause = _exit_cause(self.process.exitcode)
            return job.failed(f"worker {cause} during {job.name}", now - self.started, infrastructure=True), True
        held = _held(self.process.pid)
        self.stop()
        if held:
            error = f"{job.name} ran past its limit of {job.limit_s} s while held (SIGSTOP); its worker was stopped"
            return job.failed(error, now - self.started, infrastructure=True), True
        error = f"{job.name} ran past its limit of {job.limit_s} s; its worker was stopped"
        return job.failed(error, now - self.started), True

    def stop(self) -> None:
        """Kill the worker and every process of its group (what its jobs' players forked), and reap it."""
        self._kill_group()
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self._kill_group()  # a fork that outlived the worker
        self.connection.close()

    def _kill_group(self) -> None:
        pid = self.process.pid
        if pid is not None:
            with suppress(ProcessLookupError, PermissionError):  # no group yet, or none left
                os.killpg(pid, signal.SIGKILL)


class LocalExecutor:
    """A pool of ``workers`` supervised processes on this machine, forked from a fresh server process that
    imported the jobs' code once (no threads or state of this process reach them). A worker that dies fails
    its job as an infrastructure failure and is replaced; one whose job runs past its limit is stopped and
    replaced. One worker is a pool of one process, supervised as any other: a player stuck in native code,
    which no alarm in its own process interrupts, is stopped too."""

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def run(self, jobs: Sequence[Job[ResultT]]) -> Iterator[ResultT]:
        if not jobs:
            return
        context = get_context("forkserver")
        context.set_forkserver_preload(_preload(jobs))
        lifeline, driver_end = context.Pipe(duplex=False)
        todo: deque[Job[ResultT]] = deque(jobs)
        with clock.stop_aware():  # a stop of this process (Ctrl-Z until fg) is no job's time
            pool: list[_Worker] = []
            try:
                pool = [_Worker(context, lifeline) for _ in range(min(self.workers, len(jobs)))]
                for worker in pool:
                    worker.give(todo.popleft())
                while busy := [worker for worker in pool if worker.job is not None]:
                    deadlines = [worker.deadline for worker in busy if worker.deadline is not None]
                    timeout = max(0.0, min(deadlines) - clock.running()) if deadlines else None
                    ready = set(wait([w.connection for w in busy] + [w.process.sentinel for w in busy], timeout))
                    now = clock.running()
                    for index, worker in enumerate(pool):
                        deadline = worker.deadline
                        answered = bool({worker.connection, worker.process.sentinel} & ready)
                        if worker.job is None or not (answered or (deadline is not None and now > deadline)):
                            continue
                        result, replace = worker.outcome(now, answered)
                        if replace:
                            pool[index] = worker = _Worker(context, lifeline)
                        yield result  # type: ignore[misc]
                        if todo:
                            worker.give(todo.popleft())
            finally:  # interrupted, busy workers are told to end and given GRACE_S (one stuck in native code is killed)
                busy = [worker for worker in pool if worker.job is not None and worker.process.is_alive()]
                for worker in busy:
                    with suppress(ProcessLookupError):
                        os.kill(worker.process.pid, END_NOW)
                ending = time.monotonic() + GRACE_S
                for worker in busy:
                    worker.process.join(max(0.0, ending - time.monotonic()))
                for worker in pool:
                    worker.stop()
                lifeline.close()
                driver_end.close()


def make_executor(backend: str, workers: int, address: str | None = None) -> Executor:
    """The executor for ``--backend``; ``address`` only means something to Ray, and is checked here. More
    local workers than cores is allowed, with a warning (each is a process and an emulator)."""
    if backend == "local":
        cores = os.cpu_count() or 1
        if workers > cores:
            message = f"--workers {workers} is more than the {cores} cores here: the matches take longer, not less"
            warnings.warn(message, stacklevel=2)
        if address is not None:
            raise BackendError("--address is for --backend ray")
        return LocalExecutor(workers)
    if backend == "ray":
        if importlib.util.find_spec("ray") is None:
            raise BackendError("the ray backend needs Ray: pip install 'mprl-arena[ray]'")
        from tournaments.competitions.ray_backend import RayExecutor, check_ray_address

        if address is not None:
            check_ray_address(address)
        return RayExecutor(workers, address)
    raise BackendError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
