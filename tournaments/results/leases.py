"""Who writes a run: one live writer per run of a results file, the others refused before they play anything.

A writer holds an advisory lock (POSIX ``lockf``) on the run's slot of a lock file beside the results file
(``FILE.lock``, beside the file a symlink given for it leads to, so that every name of one file shares one
lock file), and writes its process id into that slot, so that a refused writer can name it. The kernel
drops the locks of a process that ends, however it ends (``SIGKILL`` too), so a slot is held exactly while
its writer lives, and a killed run is free to resume at once. Readers take no lock.

A lease is of one file: the identity (device and inode) of the file at the path when its first run is taken
is checked before every unit of work commits (:meth:`Leases.check`), so that a results file moved, removed
or replaced while a run writes it stops the run (:class:`MovedFileError`) instead of its results going on
into a file that is no longer at the path.

POSIX locks belong to a process, not to an open file, and closing any descriptor of the file drops all of
the process's locks on it; so each lock file is opened once per process (:data:`_OPEN`), shared by every
store of that file in it, and closed when its last slot is given back. A second writer of the same run
within one process is refused as well. Where there are no advisory locks (Windows) runs are not leased.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from arena.core.errors import UserError

try:
    import fcntl
except ImportError:  # Windows: no advisory locks (see the module docstring)
    fcntl = None

KINDS = ("tournament", "training", "league")
SLOT = 24  # bytes per run in the lock file: the writer's process id, as text


class RunBusyError(UserError):
    """A run that another live process is writing."""


class MovedFileError(UserError):
    """A results file that is no longer at its path (moved, removed or replaced) while a run writes it."""


@dataclass
class _LockFile:
    descriptor: int
    held: set[int] = field(default_factory=set)


_OPEN: dict[tuple[int, int], _LockFile] = {}  # (device, inode) of each lock file this process has open


def _identity(path: Path) -> tuple[int, int] | None:
    """(device, inode) of the file at ``path`` (a symlink followed), None where there is none."""
    try:
        status = os.stat(path)
    except OSError:
        return None
    return status.st_dev, status.st_ino


def lock_path(results: Path) -> Path:
    """The lock file of a results file."""
    return results.with_name(results.name + ".lock")


class Leases:
    """The runs one open store writes: :meth:`take` claims a run, :meth:`release` gives back all it holds."""

    def __init__(self, results: Path) -> None:
        self.results = results
        self._key: tuple[int, int] | None = None
        self._mine: set[int] = set()
        self._identity: tuple[int, int] | None = None  # (device, inode) of the file at ``results``

    def _open(self) -> _LockFile:
        if self._key in _OPEN:  # this store's, or another store's of the same file
            return _OPEN[self._key]
        path = lock_path(Path(os.path.realpath(self.results)))
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        status = os.fstat(descriptor)
        key = (status.st_dev, status.st_ino)
        if key in _OPEN:
            os.close(descriptor)  # closing it after the lock would drop this process's locks (see above)
        else:
            _OPEN[key] = _LockFile(descriptor)
        self._key = key
        return _OPEN[key]

    def take(self, kind: str, run_id: int) -> None:
        """Hold run ``run_id`` of ``kind`` for this store, or raise :class:`RunBusyError` naming its writer."""
        if fcntl is None:
            return
        offset = (run_id * len(KINDS) + KINDS.index(kind)) * SLOT
        if offset in self._mine:
            return
        try:
            lock = self._open()
        except OSError as error:
            raise RunBusyError(f"cannot lock {kind} {run_id} of {self.results}: {error.strerror}") from None
        if offset in lock.held:
            raise RunBusyError(f"{kind} {run_id} in {self.results} is already being written by this process")
        try:
            fcntl.lockf(lock.descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB, SLOT, offset, os.SEEK_SET)
        except OSError:
            holder = os.pread(lock.descriptor, SLOT, offset).decode(errors="replace").strip("\0 \n")
            who = f"process {holder}" if holder.isdigit() else "another process"
            raise RunBusyError(
                f"{kind} {run_id} in {self.results} is being written by {who}; wait for it to end (or stop it), "
                "then rerun to resume"
            ) from None
        os.pwrite(lock.descriptor, f"{os.getpid()}".ljust(SLOT - 1).encode() + b"\n", offset)
        lock.held.add(offset)
        self._mine.add(offset)
        if self._identity is None:
            self._identity = _identity(self.results)

    def check(self) -> None:
        """Raise :class:`MovedFileError` if the file at the results file's path is not the one whose runs
        this store holds: it was moved, removed or replaced since (nothing to check before a run is held)."""
        if self._identity is not None and _identity(self.results) != self._identity:
            raise MovedFileError(
                f"{self.results} was moved, removed or replaced while this run wrote it: stopped, and nothing more "
                "is written; put the file back (or give its new path) and rerun to resume"
            )

    def release(self) -> None:
        """Give back every run this store holds (closing the lock file once no store of it holds one)."""
        lock = _OPEN.get(self._key) if self._key is not None else None
        if lock is None:
            return
        for offset in self._mine:
            fcntl.lockf(lock.descriptor, fcntl.LOCK_UN, SLOT, offset, os.SEEK_SET)
            lock.held.discard(offset)
        self._mine.clear()
        if not lock.held:
            os.close(_OPEN.pop(self._key).descriptor)
