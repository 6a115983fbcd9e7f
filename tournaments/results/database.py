"""The SQLite file behind a results store (:mod:`tournaments.results.store`): opened writable in WAL mode or
read-only, created whole, its format and schema version checked, and SQLite's errors said as one line.

A new file is set up whole in a temporary file beside it and linked into place only if nothing is there yet,
so that racing openers of one new file share the first one linked, and no open ever deletes a file. Its
header names it (``PRAGMA application_id``, "MPRL") and its schema version (``PRAGMA user_version``): a file
of another version is refused, naming both. A file SQLite can open is opened by SQLite alone (its journal
mode too is asked through the connection): opening it through a second descriptor and closing that would
drop the POSIX locks SQLite holds on it. Only the header of a file it cannot open read-only is read
directly (:func:`_in_wal_mode`).
"""

from __future__ import annotations

import functools
import os
import sqlite3
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol, TypeVar

from arena.core.errors import UserError
from arena.core.files import OutputError, folder_problem, parse_json, publish, temporary_beside
from tournaments.results.leases import lock_path

APPLICATION_ID = 0x4D50524C  # "MPRL", in the SQLite header, so a results file says what it is


class StoreError(UserError):
    """A results file that cannot be used: missing, unwritable, not SQLite, not a results store, of another
    schema version, or damaged."""


class _OnFile(Protocol):
    path: Path


Method = TypeVar("Method", bound=Callable[..., Any])


def guarded(method: Method) -> Method:
    """SQLite's errors on a damaged, full, locked or vanished file as one :class:`StoreError` naming the
    file (the ``path`` of the method's object). A unit of work that fails is rolled back whole (every write
    is one transaction), so the file stays as it was before it."""

    @functools.wraps(method)
    def on_file(self: _OnFile, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except sqlite3.DatabaseError as error:
            raise store_error(self.path, error) from error

    return on_file  # type: ignore[return-value]


def store_error(path: Path, error: sqlite3.DatabaseError) -> StoreError:
    """What an SQLite error means for the user of a results file."""
    text = str(error)
    if "malformed" in text or "not a database" in text or isinstance(error, sqlite3.DataError):
        return StoreError(f"{path} is corrupt ({text}); nothing was changed: restore it from a copy")
    if "full" in text:
        return StoreError(f"disk full writing {path}; the last unit of work was rolled back, the rest is kept")
    if "readonly" in text:
        return StoreError(f"cannot write {path}: the file or its folder is read-only")
    if "locked" in text or "busy" in text:
        return StoreError(f"{path} is locked by another process; try again when it is done")
    return StoreError(f"cannot use {path} as a results file: {text}")


def decoded(path: Path, text: str, what: str = "statistics") -> Any:
    """A JSON column of the file; a :class:`StoreError` if it is not JSON, or is nested deeper than JSON the
    project writes can be (a damaged or tampered file)."""
    try:
        return parse_json(text)
    except (TypeError, ValueError) as error:
        raise StoreError(f"{path} is corrupt: a stored {what} is not JSON ({error})") from error


@contextmanager
def immediate(db: sqlite3.Connection) -> Iterator[None]:
    """One write transaction that takes the file's write lock at its start (``BEGIN IMMEDIATE``), so that
    what it reads stays true until it commits: concurrent openers and starters take turns."""
    db.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        db.rollback()
        raise
    db.commit()


def open_database(path: Path, schema: str, version: int, readonly: bool) -> sqlite3.Connection:
    """The results file at ``path``: an existing one, checked (an SQLite file, a results file, of schema
    ``version``, undamaged); or, writable, a new one with the tables of ``schema``. A writable file is in
    WAL mode. ``readonly`` changes nothing in the file."""
    _check_regular(path)
    if readonly and not path.is_file():
        raise StoreError(f"no results file {path}")
    if not readonly:
        _check_writable(path)
        if not path.exists():
            _create(path, schema, version)
    db = _connect(path, readonly)
    try:
        db = _checked(db, path, version, readonly)
        if not readonly:
            if db.execute("PRAGMA journal_mode").fetchone()[0] != "wal":
                db.execute("PRAGMA journal_mode = WAL")
            _set_up(db, schema, version)
    except BaseException as error:
        db.close()
        if isinstance(error, sqlite3.DatabaseError):
            raise store_error(path, error) from error
        raise
    return db


def _connect(path: Path, readonly: bool, immutable: bool = False) -> sqlite3.Connection:
    mode = "ro&immutable=1" if immutable else "ro" if readonly else "rw"
    try:
        return sqlite3.connect(f"{path.resolve().as_uri()}?mode={mode}", uri=True, timeout=30)
    except sqlite3.Error as error:  # e.g. a folder that holds no files (/proc)
        raise StoreError(f"cannot open {path} as a results file: {error}") from error


def _check_regular(path: Path) -> None:
    """Refuse, before SQLite opens it, a path (or the end of a symlink) that is there but neither a regular file
    nor a directory (:func:`_check_writable` says that one): SQLite would read a device as an empty file and
    write its journal beside it (``/dev/null-journal``), and block on a FIFO."""
    try:
        mode = path.stat().st_mode
    except OSError:  # nothing there (or nothing to see): the open says what is wrong
        return
    if not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):
        raise StoreError(f"{path} is not a regular file (a device, FIFO or socket); a results file is one")


def companions(path: Path) -> list[Path]:
    """The files kept beside the results file ``path``: its lock file (:mod:`tournaments.results.leases`) and
    SQLite's write-ahead log, shared-memory index and rollback journal, all beside the file a symlink given for
    it leads to."""
    real = Path(os.path.realpath(path))
    return [lock_path(real), *(real.with_name(real.name + suffix) for suffix in ("-wal", "-shm", "-journal"))]


def _check_writable(path: Path) -> None:
    if path.is_dir():
        raise StoreError(f"{path} is a directory, not a results file")
    if (problem := folder_problem(path)) is not None:
        raise StoreError(f"cannot write {path}: {problem}")
    # SQLite writes FILE-wal and FILE-shm beside the file, so the directory must be writable too.
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise StoreError(f"cannot write {path}: permission denied")


def _header(version: int) -> str:
    return f"PRAGMA application_id = {APPLICATION_ID}; PRAGMA user_version = {version};"


def _create(path: Path, schema: str, version: int) -> None:
    """Make a new results file at ``path``, set up whole before it appears there: its tables are written
    into a temporary file beside it, which is then linked to ``path`` only if nothing is there yet (a racing
    opener may have made it meanwhile: that one is kept and used). A set-up that fails (a full disk)
    removes only its own temporary file."""
    try:
        with temporary_beside(path) as temporary:
            db = sqlite3.connect(temporary)
            try:
                db.executescript(f"BEGIN; {_header(version)} {schema} COMMIT;")
                db.execute("PRAGMA journal_mode = WAL")
            except sqlite3.DatabaseError as error:
                raise store_error(path, error) from error
            finally:
                db.close()
            publish(temporary, path)  # or not: another opener made it meanwhile, and that one is used
    except OutputError as error:
        raise StoreError(str(error)) from None


def _tables(db: sqlite3.Connection) -> int:
    return int(db.execute("SELECT count(*) FROM sqlite_master").fetchone()[0])


def _set_up(db: sqlite3.Connection, schema: str, version: int) -> None:
    """The tables of an SQLite file that has none (an empty file given as the results file), made in one
    transaction: of two openers of it, the first makes them and the second finds them."""
    with immediate(db):
        if not _tables(db):
            for statement in f"{_header(version)} {schema}".split(";"):
                if statement.strip():
                    db.execute(statement)


def _checked(db: sqlite3.Connection, path: Path, version: int, readonly: bool) -> sqlite3.Connection:
    """``db`` (or, for a WAL-mode file in a read-only folder, an immutable open of it) once it is known to
    be an undamaged results file of schema ``version``, or an empty SQLite file to set up."""
    try:
        application_id = db.execute("PRAGMA application_id").fetchone()[0]
    except sqlite3.OperationalError as error:  # the file cannot be opened at all
        if not readonly or not _in_wal_mode(path):
            raise StoreError(f"cannot open {path} as a results file: {error}") from error
        _check_merged(path)
        db.close()
        db = _connect(path, True, immutable=True)
        application_id = db.execute("PRAGMA application_id").fetchone()[0]
    except sqlite3.DatabaseError as error:
        raise StoreError(f"{path} is not an SQLite results file ({error})") from error
    try:
        _check_contents(db, path, application_id, version, readonly)
    except BaseException:
        db.close()  # the immutable open, if it was made (closing twice is harmless)
        raise
    return db


def _check_contents(db: sqlite3.Connection, path: Path, application_id: int, version: int, readonly: bool) -> None:
    tables = _tables(db)
    if application_id != APPLICATION_ID and tables:
        raise StoreError(f"{path} is an SQLite database but not an MPRL Arena results file")
    if readonly and not tables:
        raise StoreError(f"{path} holds no tournament")
    found = db.execute("PRAGMA user_version").fetchone()[0]
    if tables and found != version:
        raise StoreError(
            f"{path} is a results file of schema version {found}; this arena reads schema version {version}"
        )
    problems = [row[0] for row in db.execute("PRAGMA quick_check(3)")]
    if problems != ["ok"]:  # never read from, nor write into, a damaged file
        raise StoreError(f"{path} is corrupt ({'; '.join(problems)}); nothing was changed: restore it from a copy")


def _in_wal_mode(path: Path) -> bool:
    """Whether the SQLite header of ``path`` says WAL mode (file format versions 2 at bytes 18 and 19)."""
    try:
        with path.open("rb") as file:
            header = file.read(20)
    except OSError:
        return False
    return header[:16] == b"SQLite format 3\x00" and header[18:20] == b"\x02\x02"


def _check_merged(path: Path) -> None:
    """A WAL-mode file whose folder cannot take the ``-shm`` file SQLite needs to read it is read as an
    immutable file, which is exact only when no ``-wal`` file holds changes not merged into it yet."""
    wal = path.with_name(path.name + "-wal")
    if wal.exists() and wal.stat().st_size > 0:
        raise StoreError(
            f"cannot read {path}: changes not yet merged into it are in {wal.name}, and its folder is "
            "read-only (SQLite needs to write beside it); open it once where its folder is writable, or copy "
            f"{path.name} and {wal.name} to a writable folder"
        )
