"""Where matches are played: a local process pool (the default) or a Ray cluster.

Both take the scheduled :class:`~tournaments.competitions.schedule.MatchTask` s and yield a
:class:`~tournaments.results.store.MatchRecord` for each as soon as it finishes, in whatever order they
finish; the caller (the driver) alone writes them to the results file. A match that raises is
yielded as a record with the traceback in ``error`` and no games, and the others go on.

Each match builds its players afresh from their specs (:func:`tournaments.play.match.play_match`), so
nothing a player learns in one match reaches another, and a result does not depend on which worker
played it or what it played before.
"""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
import threading
import time
import traceback
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import suppress
from multiprocessing import get_context
from multiprocessing.connection import Connection
from typing import Protocol

from arena.core.errors import UserError
from tournaments.competitions.schedule import MatchTask
from tournaments.play.match import play_match
from tournaments.results.store import MatchRecord

BACKENDS = ("local", "ray")


class BackendError(UserError):
    """A backend that cannot run: unknown, not installed, or a Ray cluster that cannot be reached."""


def play(task: MatchTask) -> MatchRecord:
    """Play one scheduled match (in a worker); an exception becomes the record's ``error``."""
    started = time.perf_counter()
    try:
        match = play_match(
            task.right,
            task.left,
            task.games,
            task.seed,
            points_to_win=task.points_to_win,
            max_steps=task.max_steps,
            learn=task.learn,
        )
    except Exception:
        return MatchRecord(task.right, task.left, task.seed, [], time.perf_counter() - started, traceback.format_exc())
    return MatchRecord(task.right, task.left, task.seed, match.games, time.perf_counter() - started)


class Executor(Protocol):
    """Plays matches and yields their records as they finish."""

    def run(self, tasks: list[MatchTask]) -> Iterator[MatchRecord]: ...


def _preload() -> list[str]:
    """What the fork server imports once so that no worker imports it again: the game and tournament
    code with their libraries (numpy, scipy, the emulator) and, when the driver was run by name
    (``arena ...`` runs ``arena.cli.app``), every module of its package it has imported (each worker
    still re-runs the main module's own lines, as any spawned process does, but imports nothing)."""
    main = getattr(sys.modules["__main__"], "__spec__", None)
    if main is None:
        return ["tournaments.competitions.roundrobin"]
    package = main.name.partition(".")[0]
    own = [name for name in list(sys.modules) if name.partition(".")[0] == package and name != main.name]
    return ["tournaments.competitions.roundrobin", *own]


def _start_worker(lifeline: Connection) -> None:
    """Set up a pool worker: one thread each (K workers on K cores: a player built on torch must not
    start a thread per core in every worker; Ray does the same), and exit as soon as the driver is
    gone, even killed by SIGKILL, instead of playing matches nobody will store."""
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
    imported the game code once (no threads or state of this process reach them); with one worker,
    the matches are played in this process, one after the other (no pool to start, a debugger works)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def run(self, tasks: list[MatchTask]) -> Iterator[MatchRecord]:
        workers = min(self.workers, len(tasks))
        if workers <= 1:
            yield from map(play, tasks)
            return
        context = get_context("forkserver")
        context.set_forkserver_preload(_preload())
        lifeline, driver_end = context.Pipe(duplex=False)
        with lifeline, driver_end, ProcessPoolExecutor(workers, context, _start_worker, (lifeline,)) as pool:
            pending: set[Future[MatchRecord]] = {pool.submit(play, task) for task in tasks}
            try:
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        yield future.result()
            finally:
                for future in pending:
                    future.cancel()


class RayExecutor:
    """Each match a Ray task (one CPU each) on the cluster at ``address``, or on a local Ray started
    with ``workers`` CPUs when no address is given and Ray is not running yet. The cluster's workers
    must be able to import this project (install it there, as here)."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers, self.address = workers, address

    def run(self, tasks: list[MatchTask]) -> Iterator[MatchRecord]:
        if not tasks:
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
            remote_play = ray.remote(num_cpus=1)(play)
            pending = {remote_play.remote(task): task for task in tasks}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                task = pending.pop(done[0])
                try:
                    record = ray.get(done[0])
                except ray.exceptions.RayError as error:  # the worker itself died (play() catches the rest)
                    record = MatchRecord(task.right, task.left, task.seed, [], 0.0, f"{type(error).__name__}: {error}")
                yield record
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
