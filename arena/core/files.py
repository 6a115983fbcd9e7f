"""Every file the project writes is written atomically: a reader never sees half a file, and a crash never
leaves one.

The one mechanism is :func:`atomic_writer`: the data goes to a temporary file beside the target (named
``.NAME.RANDOM.partial`` plus the target's suffix, so that writers that pick a format by the suffix, as
OpenCV's video writer does, still can), which is flushed to disk (``fsync``) and then renamed over the
target, so the target is at every moment absent, the old file or the complete new one, even after a
``SIGKILL`` or a power cut. On any failure the temporary file is removed; a full disk is one
:class:`OutputError` line ("disk full writing X"), never a traceback. Only a regular file (or nothing)
is ever replaced: a device node, a FIFO or a directory at the target is refused, so that
``--json /dev/full --overwrite`` run as root cannot replace the device. A symlink is followed: the file it
points to is replaced and the link kept.

Only ``SIGKILL`` (or a crash) can leave a temporary file behind. Its name says whose it is, and the next
write of the same target removes it; :func:`remove_partials` clears a whole folder when a run takes it up
again. Neither ever removes a temporary file that a live writer is still writing: a writer holds an
advisory lock (``flock``) on its temporary file until it is renamed or removed, the kernel drops the locks
of a killed process, and only a file nobody holds locked is stale. (Where there are no such locks,
Windows, a write leaves other temporary files alone and only :func:`remove_partials` clears them.)
"""

from __future__ import annotations

import errno
import json
import os
import re
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from arena import __version__
from arena.core.errors import UserError

try:
    import fcntl
except ImportError:  # Windows: no advisory locks (see the module docstring)
    fcntl = None

PARTIAL = ".partial"  # in the name of every temporary file of atomic_writer, and of nothing else
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_ROOM = 1 << 20  # a filesystem with less free space than this is full to a writer that gave up silently


class OutputError(UserError):
    """An output file that cannot be written: a full disk, a folder without write permission, or a target
    that is not a regular file."""


def target_of(path: str | Path) -> Path:
    """The file a write to ``path`` replaces: ``path`` itself, or the end of the symlink chain it starts."""
    path = Path(path)
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def check_replaceable(path: str | Path) -> None:
    """Refuse a target that exists and is not a regular file (a device, a FIFO, a socket, a directory)."""
    target = target_of(path)
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        return
    except NotADirectoryError:
        raise OutputError(f"cannot write {path}: {folder_problem(path)}") from None
    except OSError as error:
        raise OutputError(f"cannot write {path}: {error.strerror}") from None
    if stat.S_ISDIR(mode):
        raise OutputError(f"{path} is a directory, not a file")
    if not stat.S_ISREG(mode):
        raise OutputError(f"{path} is not a regular file (a device, FIFO or socket); refusing to replace it")


def folder_problem(path: str | Path) -> str | None:
    """Why the folder ``path`` is in cannot take it, or None if it can: ``directory D does not exist``, or
    ``F is a file, not a directory`` when a part of the folder's path is a file."""
    parent = Path(path).parent
    if parent.is_dir():
        return None
    existing = next((above for above in (parent, *parent.parents) if above.exists()), None)
    if existing is not None and not existing.is_dir():
        return f"{existing} is a file, not a directory"
    return f"directory {parent} does not exist"


def _failure(path: Path, error: OSError) -> OutputError:
    if error.errno in _FULL:
        return OutputError(f"disk full writing {path}; the earlier file, if any, is unchanged")
    return OutputError(f"cannot write {path}: {error.strerror or error}")


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (a no-op where folders cannot be opened, e.g. Windows)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass  # some filesystems refuse fsync on a folder; the rename is still atomic
    finally:
        os.close(descriptor)


def _partials_of(target: Path) -> list[Path]:
    """The temporary files of writes to ``target`` in its folder: ``.NAME.RANDOM.partial`` + suffix."""
    pattern = re.compile(rf"\.{re.escape(target.name)}\.[a-z0-9_]+{re.escape(PARTIAL + target.suffix)}")
    try:
        with os.scandir(target.parent) as entries:
            return [Path(entry.path) for entry in entries if pattern.fullmatch(entry.name)]
    except OSError:  # no folder there (the write itself then says so) or one that cannot be listed
        return []


def _remove_if_stale(path: Path) -> bool:
    """Remove a temporary file that no live writer holds (see the module docstring); whether it did.
    Without advisory locks every file passed is removed: callers pass only files known to be stale there."""
    if fcntl is None:
        path.unlink(missing_ok=True)
        return True
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:  # gone already, a symlink, or not ours to open
        return False
    try:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):
            return False
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)  # fails while its writer lives
        path.unlink(missing_ok=True)
        return True
    except OSError:  # held by a live writer, or a filesystem without locks: left alone
        return False
    finally:
        os.close(descriptor)


def _new_temporary(target: Path, path: str | Path) -> tuple[int, Path]:
    """A new empty temporary file beside ``target``, open and locked as a live writer's."""
    while True:
        try:
            descriptor, name = tempfile.mkstemp(
                dir=target.parent, prefix=f".{target.name}.", suffix=PARTIAL + target.suffix
            )
        except OSError as error:
            raise _failure(Path(path), error) from None
        if fcntl is None:
            return descriptor, Path(name)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX)
            ours = os.path.samestat(os.fstat(descriptor), os.stat(name))
        except FileNotFoundError:  # another write's clean-up removed it before it was locked: a new one
            ours = False
        except OSError:  # a filesystem without locks: nobody can lock it to remove it either
            return descriptor, Path(name)
        if ours:
            return descriptor, Path(name)
        os.close(descriptor)


@contextmanager
def temporary_beside(path: str | Path) -> Iterator[Path]:
    """A new empty temporary file beside ``path``'s target, for writers that need a path of their own
    (OpenCV); it is removed unless the block renamed it (:func:`commit`). The stale temporary files of
    earlier writes to the same target are removed first."""
    target = target_of(path)
    check_replaceable(target)
    if fcntl is not None:
        for stale in _partials_of(target):
            _remove_if_stale(stale)
    descriptor, temporary = _new_temporary(target, path)
    try:
        yield temporary
    finally:
        temporary.unlink(missing_ok=True)
        os.close(descriptor)  # the lock goes with it, after the file is renamed or removed


def _flush_as_plain_file(temporary: Path) -> None:
    """Flush ``temporary`` to disk and give it the permissions a plain new file gets (its own are private)."""
    with open(temporary, "rb+") as file:
        os.fsync(file.fileno())
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)


def commit(temporary: Path, path: str | Path, problem: Callable[[Path], str | None] | None = None) -> None:
    """Flush ``temporary`` to disk, give it the permissions a plain new file gets (the temporary file's own
    are private) and rename it over ``path``'s target. ``problem``, for a writer that does not report its
    write errors (OpenCV's video writer), reads the flushed file back and says what is wrong with it, or None
    where it is whole: a file with a problem is one :class:`OutputError` ("disk full writing X" where its
    filesystem has no room left) and the target stays as it was."""
    target = target_of(path)
    try:
        _flush_as_plain_file(temporary)
        wrong = None if problem is None else problem(temporary)
        if wrong is not None:
            if _no_room(target.parent):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            raise OutputError(f"cannot write {path}: {wrong}; the earlier file, if any, is unchanged")
        check_replaceable(target)  # again: something may have appeared there while the data was written
        os.replace(temporary, target)
    except OSError as error:
        raise _failure(Path(path), error) from None
    _fsync_folder(target.parent)


def _no_room(folder: Path) -> bool:
    """Whether the filesystem of ``folder`` has less than :data:`_ROOM` bytes left for this user."""
    try:
        found = os.statvfs(folder)
    except (OSError, AttributeError):  # no statvfs (Windows) or no folder: nothing known
        return False
    return found.f_bavail * found.f_frsize < _ROOM


def publish(temporary: Path, path: str | Path) -> bool:
    """Flush ``temporary`` to disk, give it the permissions a plain new file gets and link it to ``path`` only
    if nothing is there (never replacing what another process put there meanwhile); whether it did. The
    temporary file is still removed by its :func:`temporary_beside` block."""
    try:
        _flush_as_plain_file(temporary)
        os.link(temporary, path)
    except FileExistsError:
        return False
    except OSError as error:
        raise _failure(Path(path), error) from None
    _fsync_folder(Path(path).parent)
    return True


@contextmanager
def atomic_writer(path: str | Path) -> Iterator[IO[bytes]]:
    """A binary file to write ``path``'s new content into; it replaces ``path`` when the block ends without
    an exception, and nothing changes otherwise (see the module docstring)."""
    with temporary_beside(path) as temporary:
        try:
            with open(temporary, "wb") as file:
                yield file
        except OSError as error:
            raise _failure(Path(path), error) from None
        commit(temporary, path)


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write a file atomically (:func:`atomic_writer`)."""
    with atomic_writer(path) as file:
        file.write(data)


def write_text(path: str | Path, text: str) -> None:
    """Write a UTF-8 text file atomically (:func:`atomic_writer`)."""
    write_bytes(path, text.encode())


def json_document(payload: dict[str, Any]) -> str:
    """The JSON the project writes: the payload with the command line and version."""
    return json.dumps({"arena_version": __version__, "command": sys.argv, **payload}, indent=2)


MAX_JSON_DEPTH = 64  # the deepest nesting of arrays and objects a JSON file the project reads back may have
_JSON_NESTING = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')  # a string (skipped whole) or a bracket


def parse_json(text: str) -> Any:
    """``json.loads(text)`` for a file the project wrote and reads back (a checkpoint's header, a folder's
    claim, a batch job's results), refusing with :class:`ValueError`, before it is parsed, a document nested
    deeper than :data:`MAX_JSON_DEPTH` (a forged one, which would otherwise raise RecursionError)."""
    depth = 0
    for token in _JSON_NESTING.finditer(text):
        bracket = token.group()
        if bracket in "[{":
            depth += 1
            if depth > MAX_JSON_DEPTH:
                raise ValueError(f"JSON nested deeper than {MAX_JSON_DEPTH} levels")
        elif bracket in "]}":
            depth -= 1
    return json.loads(text)


def write_json(path: str | Path, payload: dict[str, Any]) -> None:
    """Write JSON atomically, with the command line and version (:func:`json_document`)."""
    write_text(path, json_document(payload))


def remove_partials(folder: str | Path) -> list[Path]:
    """Remove the temporary files that killed writers left in ``folder`` and below (nothing else carries
    :data:`PARTIAL` in its name, and a live writer's are left alone; without advisory locks every one is
    removed, so there this is only for a folder one run owns); returns them."""
    removed = []
    for path in Path(folder).rglob(f".*{PARTIAL}*"):
        if path.is_file() and not path.is_symlink() and _remove_if_stale(path):
            removed.append(path)
    return removed
