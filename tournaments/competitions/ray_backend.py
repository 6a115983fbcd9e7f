"""The Ray backend of :mod:`tournaments.competitions.executors`: each job a Ray task on a cluster, with the
project's code shipped to nodes that do not have it, and a task that failed through no fault of its job (its
worker or node died, or its node cannot import the job's code) tried again, spread over the nodes, before
it is an infrastructure failure."""

from __future__ import annotations

import socket
from collections.abc import Iterator, Sequence
from contextlib import suppress
from pathlib import Path

from tournaments.competitions.jobs import BackendError, Job, ResultT, run_job

RAY_TRIES = (
    4  # tries of a job whose Ray task failed through no fault of its own, before it is an infrastructure failure
)
PACKAGES = ("arena", "agents", "tournaments")  # the project's code, shipped to a Ray cluster's nodes


def _running_cluster() -> str | None:
    """The address of the Ray cluster this machine runs (``ray start``, ``RAY_ADDRESS``), if any: where
    ``ray.init()`` without an address would connect, found by the lookup ``ray.init()`` itself makes. Ray has no
    public call for it, and ``address="auto"`` is not the same lookup: it also joins any Ray instance it finds
    running here, another driver's own included."""
    from ray._private import services

    try:
        return services.canonicalize_bootstrap_address(None, None)
    except ConnectionError:
        return None


def shipped_code() -> dict[str, object]:
    """The ``runtime_env`` that gives every node of a cluster this project's code: its packages as
    ``py_modules`` (uploaded once per version, cached by Ray), without byte code."""
    root = Path(__file__).resolve().parents[2]
    return {"py_modules": [str(root / package) for package in PACKAGES], "excludes": ["__pycache__", "*.pyc"]}


class RayExecutor:
    """Each job a Ray task (one CPU each) on the cluster at ``address`` (``auto``: the one this machine
    belongs to), on the running local cluster when none is given and one runs (``ray start``), or else on a
    local Ray started here with ``workers`` CPUs. A cluster that was not started here gets the project's code
    with its tasks (:func:`shipped_code`), so a node needs only the project's dependencies. A job's own
    exceptions are its result (:func:`~tournaments.competitions.jobs.run_job`), so a task that raises failed
    outside the job: its worker or node died, or the node cannot import the job (it lacks a dependency). Such
    a job is tried again, spread over the nodes, :data:`RAY_TRIES` times in all; after that it is an
    infrastructure failure, which names the tries."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers, self.address = workers, address

    def run(self, jobs: Sequence[Job[ResultT]]) -> Iterator[ResultT]:
        if not jobs:
            return
        import ray

        started_here = not ray.is_initialized()
        if started_here:
            address = self.address or _running_cluster()
            try:
                if address is None:
                    ray.init(
                        num_cpus=self.workers, include_dashboard=False, log_to_driver=False, logging_level="WARNING"
                    )
                else:
                    ray.init(address=address, runtime_env=shipped_code(), log_to_driver=False, logging_level="WARNING")
            except (ConnectionError, RuntimeError, ValueError) as error:
                raise BackendError(f"cannot start or reach Ray at {address or 'a local cluster'}: {error}") from error
        pending: dict[object, tuple[Job[ResultT], int]] = {}  # a task: its job and the tries so far
        try:
            remote_run = ray.remote(num_cpus=1, max_retries=0, retry_exceptions=False)(run_job)
            pending = {remote_run.remote(job): (job, 1) for job in jobs}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                job, tries = pending.pop(done[0])
                try:
                    result = ray.get(done[0])
                except ray.exceptions.RayError as error:  # its worker or node died, or cannot import the job
                    if tries < RAY_TRIES:
                        pending[remote_run.options(scheduling_strategy="SPREAD").remote(job)] = job, tries + 1
                        continue
                    cause = str(error).strip().splitlines()[-1] if str(error).strip() else ""
                    message = f"{type(error).__name__} during {job.name} after {tries} tries: {cause}"
                    result = job.failed(message, 0.0, infrastructure=True)
                yield result
        finally:
            for reference in pending:  # interrupted: nothing runs on for a driver that is gone
                with suppress(Exception):
                    ray.cancel(reference, force=True)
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
