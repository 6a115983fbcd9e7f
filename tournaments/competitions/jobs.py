"""A job for the executors (:mod:`tournaments.competitions.executors`, and Ray's in
:mod:`tournaments.competitions.ray_backend`): what a piece of work must be to run on any of them, how a worker
runs it, and the error of a backend that cannot run jobs."""

from __future__ import annotations

import time
import traceback
from typing import Protocol, TypeVar

from arena.core.errors import UserError

ResultT = TypeVar("ResultT")
ResultT_co = TypeVar("ResultT_co", covariant=True)


class BackendError(UserError):
    """A backend that cannot run: unknown, not installed, or a Ray cluster that cannot be reached."""


class Job(Protocol[ResultT_co]):
    """A piece of work for a worker: picklable, of a class its workers can import, and deterministic in
    its fields (a result must not depend on the worker that runs it)."""

    @property
    def name(self) -> str:
        """What the job is, for messages: ``match random vs tracker``."""

    @property
    def limit_s(self) -> float | None:
        """How long the job may run (it stops itself then; its worker is stopped
        :data:`~tournaments.competitions.executors.GRACE_S` later)."""

    def run(self) -> ResultT_co:
        """Do the work (in a worker) and return its result."""

    def failed(self, error: str, wall_s: float, infrastructure: bool = False) -> ResultT_co:
        """The result of a run that did not finish: ``error`` is its traceback (or how its worker
        died), ``wall_s`` how long it ran, ``infrastructure`` whether its worker died under it."""


def run_job(job: Job[ResultT]) -> ResultT:
    """Run one job (in a worker); an exception becomes ``job.failed`` with the traceback, and so does a
    ``SystemExit`` or ``KeyboardInterrupt`` that the job's own code raised (the user's Ctrl-C is
    :class:`~arena.core.signals.Interrupted`, which goes on up)."""
    started = time.perf_counter()
    try:
        return job.run()
    except (Exception, SystemExit, KeyboardInterrupt):
        return job.failed(traceback.format_exc(), time.perf_counter() - started)
