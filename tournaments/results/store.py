"""The results store: one SQLite file (WAL mode) for every kind of run, written as the work goes, so that
it survives being killed at any moment and a rerun resumes where the killed one stopped.

Tables (``sqlite3 FILE .schema`` shows them):

* ``tournament``: one row per round robin: its config as JSON, the config's SHA-256, the start time
  (ISO 8601, UTC) and the ``arena`` version that started it;
* ``match``: one row per *finished* match: both players as full specs with their sides (``right_spec``
  plays the green paddle), the match seed, the wall time, when it finished, and the traceback if the
  match failed (a failed match has no games); ``UNIQUE (tournament_id, right_spec, left_spec)``;
* ``game``: the games of each match: points per side, ``game_reward`` (the paper's metric, own minus
  opponent points, from the right player's view), steps, whether the step cap truncated it, wall
  time, each player's statistics as JSON (``{"right": {...}, "left": {...}}``), the opening it started
  from (JSON) and its fingerprint (replays of one game share it);
* ``league``: one row per pendulum league: its config as JSON, when it started, the ``arena`` version;
* ``league_episode``: every episode of every player: run (seed index) and episode (0-based), reward,
  steps in the ±5° band, steps, safety violations, falls, the player's statistics as JSON, the wall time
  and, for run 0, θ at every step (float32 bytes; the paper's Fig. 6);
* ``training``: one row per training run (``arena train``): config as JSON, its SHA-256, start, version;
* ``curve_point``: the learning curve, a row per training game or evaluation (:class:`CurvePoint`);
* ``checkpoint``: the latest checkpoint of each learner of a league run or a training run (the bytes of
  its checkpoint file), written in the same transaction as the episode or curve point it follows, so a
  resumed run goes on from exactly that point.

Every unit of work is one transaction: a match and its games, an episode, a curve point. A file holds any
number of runs of each kind, keyed by their configs; a run resumes the latest one with the same config,
and another starts when the config differs or when asked (``new``). Starting is one ``BEGIN IMMEDIATE``
transaction and each run's (key, generation) is unique, so that processes starting one config at once get
one run; the store that started or resumed a run then holds it (:mod:`tournaments.results.leases`, the
lock file ``FILE.lock`` beside it), and a second live writer of that run is refused before it plays anything.
Readers take no lock. A new file is set up whole in a temporary file and linked into place; no open ever
deletes a file, and the only row ever replaced is a match stored as an infrastructure failure (its worker
died: ``match.infrastructure``), by the same match played again. Files
written before leagues were stored as they go (a league stored whole, without wall times or θ) and
before training runs were stored still open: the missing columns and tables are added on a writable
open, and read as absent.
"""

from __future__ import annotations

import functools
import json
import os
import sqlite3
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from arena import __version__
from arena.core.errors import UserError
from arena.core.files import OutputError, folder_problem, publish, temporary_beside
from tournaments.play.match import GameResult
from tournaments.play.openings import Opening, checked_opening
from tournaments.results.configs import LeagueConfig, TournamentConfig, TrainingConfig
from tournaments.results.league import LeagueResult, PlayerResult
from tournaments.results.leases import Leases
from tournaments.results.records import CurvePoint, Episode, MatchRecord

APPLICATION_ID = 0x4D50524C  # "MPRL", in the SQLite header, so a results file says what it is
SCHEMA = """
CREATE TABLE IF NOT EXISTS tournament (
    id INTEGER PRIMARY KEY,
    config TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    started_at TEXT NOT NULL,
    arena_version TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS match (
    id INTEGER PRIMARY KEY,
    tournament_id INTEGER NOT NULL REFERENCES tournament (id),
    right_spec TEXT NOT NULL,
    left_spec TEXT NOT NULL,
    seed INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    finished_at TEXT NOT NULL,
    error TEXT,
    UNIQUE (tournament_id, right_spec, left_spec)
);
CREATE TABLE IF NOT EXISTS game (
    match_id INTEGER NOT NULL REFERENCES match (id),
    game_index INTEGER NOT NULL,
    right_points INTEGER NOT NULL,
    left_points INTEGER NOT NULL,
    game_reward INTEGER GENERATED ALWAYS AS (right_points - left_points) VIRTUAL,
    steps INTEGER NOT NULL,
    truncated INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    stats TEXT NOT NULL,
    PRIMARY KEY (match_id, game_index)
);
CREATE TABLE IF NOT EXISTS league (
    id INTEGER PRIMARY KEY,
    config TEXT NOT NULL,
    stored_at TEXT NOT NULL,
    arena_version TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS league_episode (
    league_id INTEGER NOT NULL REFERENCES league (id),
    spec TEXT NOT NULL,
    run INTEGER NOT NULL,
    episode INTEGER NOT NULL,
    reward REAL NOT NULL,
    band_steps INTEGER NOT NULL,
    steps INTEGER NOT NULL,
    violations INTEGER NOT NULL,
    falls INTEGER NOT NULL,
    stats TEXT NOT NULL,
    PRIMARY KEY (league_id, spec, run, episode)
);
CREATE TABLE IF NOT EXISTS training (
    id INTEGER PRIMARY KEY,
    config TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    started_at TEXT NOT NULL,
    arena_version TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS curve_point (
    training_id INTEGER NOT NULL REFERENCES training (id),
    point INTEGER NOT NULL,
    kind TEXT NOT NULL,
    episode INTEGER NOT NULL,
    step INTEGER NOT NULL,
    game_reward REAL NOT NULL,
    points REAL NOT NULL,
    opponent_points REAL NOT NULL,
    steps INTEGER NOT NULL,
    truncated INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    stats TEXT NOT NULL,
    opponent TEXT NOT NULL DEFAULT '',
    side TEXT NOT NULL DEFAULT 'right',
    PRIMARY KEY (training_id, point)
);
CREATE TABLE IF NOT EXISTS checkpoint (
    owner TEXT NOT NULL,
    key TEXT NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (owner, key)
);
"""
# Columns added to tables of older files: (table, column, declaration).
ADDED_COLUMNS = (
    ("league_episode", "wall_s", "REAL"),
    ("league_episode", "theta", "BLOB"),
    ("game", "opening", "TEXT"),
    ("game", "fingerprint", "TEXT"),
    ("curve_point", "opponent", "TEXT NOT NULL DEFAULT ''"),
    ("curve_point", "side", "TEXT NOT NULL DEFAULT 'right'"),
    ("match", "infrastructure", "INTEGER NOT NULL DEFAULT 0"),
    ("tournament", "generation", "INTEGER"),
    ("training", "generation", "INTEGER"),
    ("league", "generation", "INTEGER"),
)
# The key of each kind of run: (table, the column of its config or digest). The n-th run of one config (``new``
# plays a config again) has generation n, unique with it, so that two starters of one config make one run.
RUN_KEYS = (("tournament", "config_hash"), ("training", "config_hash"), ("league", "config"))


class StoreError(UserError):
    """A results file that cannot be used: missing, unwritable, not SQLite, not a results store, or
    damaged."""


Method = TypeVar("Method", bound=Callable[..., Any])


def _guarded(method: Method) -> Method:
    """SQLite's errors on a damaged, full, locked or vanished file as one :class:`StoreError` naming the
    file. A unit of work that fails is rolled back whole (every write is one transaction), so the file
    stays as it was before it."""

    @functools.wraps(method)
    def guarded(self: ResultStore, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except sqlite3.DatabaseError as error:
            raise _store_error(self.path, error) from error

    return guarded  # type: ignore[return-value]


def _store_error(path: Path, error: sqlite3.DatabaseError) -> StoreError:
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


def _decoded(path: Path, text: str, what: str = "statistics") -> Any:
    """A JSON column of the file; a :class:`StoreError` if it is not JSON (a damaged file)."""
    try:
        return json.loads(text)
    except (TypeError, ValueError) as error:
        raise StoreError(f"{path} is corrupt: a stored {what} is not JSON ({error})") from error


Config = TypeVar("Config", TournamentConfig, LeagueConfig, TrainingConfig)


def _config(path: Path, kind: type[Config], data: Any, row: str) -> Config:
    """The config of ``row`` (``tournament 3``): its JSON text, or the dict decoded from it; a
    :class:`StoreError` naming the file and the row if it does not describe one (the config's own checks,
    :class:`~tournaments.results.configs.ConfigError`: a garbled or tampered row is never used)."""
    try:
        return kind.from_dict(_decoded(path, data, "config") if isinstance(data, str) else data)
    except (AttributeError, TypeError, ValueError) as error:
        raise StoreError(f"{path} is corrupt: the {kind.__name__} of {row} does not fit ({error})") from error


@dataclass(frozen=True)
class StoredTournament:
    """A tournament row."""

    id: int
    config: TournamentConfig
    config_hash: str
    started_at: str
    arena_version: str


@dataclass(frozen=True)
class StoredLeague:
    """A league row (``wall_s``: per player, only in files that stored a league whole)."""

    id: int
    config: LeagueConfig
    started_at: str
    arena_version: str
    wall_s: dict[str, float] | None = None


@dataclass(frozen=True)
class StoredTraining:
    """A training-run row."""

    id: int
    config: TrainingConfig
    started_at: str
    arena_version: str

    @property
    def owner(self) -> str:
        """The owner of its checkpoints."""
        return f"training/{self.id}"


def league_owner(league_id: int) -> str:
    """The owner of a league's checkpoints."""
    return f"league/{league_id}"


def league_key(spec: str, run: int) -> str:
    """The key of one learner's checkpoint in a league: its spec and run."""
    return f"{run}/{spec}"


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _in_wal_mode(path: Path) -> bool:
    """Whether the SQLite header of ``path`` says WAL mode (file format versions 2 at bytes 18 and 19)."""
    try:
        with path.open("rb") as file:
            header = file.read(20)
    except OSError:
        return False
    return header[:16] == b"SQLite format 3\x00" and header[18:20] == b"\x02\x02"


def _check_writable(path: Path) -> None:
    parent = path.parent
    if path.is_dir():
        raise StoreError(f"{path} is a directory, not a results file")
    if (problem := folder_problem(path)) is not None:
        raise StoreError(f"cannot write {path}: {problem}")
    # SQLite writes FILE-wal and FILE-shm beside the file, so the directory must be writable too.
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise StoreError(f"cannot write {path}: permission denied")


def _create(path: Path) -> None:
    """Make a new results file at ``path``, set up whole before it appears there: its tables are written
    into a temporary file beside it, which is then linked to ``path`` only if nothing is there yet (a racing
    opener may have made it meanwhile: that one is kept and used). No open ever removes a results file: a
    set-up that fails (a full disk) removes only its own temporary file."""
    try:
        with temporary_beside(path) as temporary:
            db = sqlite3.connect(temporary)
            try:
                db.executescript(f"BEGIN; PRAGMA application_id = {APPLICATION_ID}; {SCHEMA} COMMIT;")
                db.execute("PRAGMA journal_mode = WAL")
            except sqlite3.DatabaseError as error:
                raise _store_error(path, error) from error
            finally:
                db.close()
            publish(temporary, path)  # or not: another opener made it meanwhile, and that one is used
    except OutputError as error:
        raise StoreError(str(error)) from None


class ResultStore:
    """An open results file. ``readonly`` opens an existing one without changing it. A writable store holds
    the runs it starts or resumes (:mod:`tournaments.results.leases`) until it is closed."""

    def __init__(self, path: str | Path, readonly: bool = False) -> None:
        self.path = Path(path)
        self._leases = Leases(self.path)
        if readonly and not self.path.is_file():
            raise StoreError(f"no results file {self.path}")
        if not readonly:
            _check_writable(self.path)
            if not self.path.exists():
                _create(self.path)
        self._db = self._connect(readonly)
        try:
            self._check_format(readonly)
            if not readonly:
                # Asked through the connection: opening the file any other way would drop its POSIX locks.
                if self._db.execute("PRAGMA journal_mode").fetchone()[0] != "wal":
                    self._db.execute("PRAGMA journal_mode = WAL")
                self._set_up()
        except BaseException as error:
            self._db.close()
            if isinstance(error, sqlite3.DatabaseError):
                raise _store_error(self.path, error) from error
            raise

    def _connect(self, readonly: bool, immutable: bool = False) -> sqlite3.Connection:
        mode = "ro&immutable=1" if immutable else "ro" if readonly else "rw"
        try:
            return sqlite3.connect(f"{self.path.resolve().as_uri()}?mode={mode}", uri=True, timeout=30)
        except sqlite3.Error as error:  # e.g. a folder that holds no files (/proc)
            raise StoreError(f"cannot open {self.path} as a results file: {error}") from error

    @contextmanager
    def _immediate(self) -> Iterator[None]:
        """One write transaction that takes the file's write lock at its start (``BEGIN IMMEDIATE``), so that
        what it reads stays true until it commits: concurrent openers and starters take turns."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.rollback()
            raise
        self._db.commit()

    def _set_up(self) -> None:
        """The tables, columns and keys this version needs, added in one transaction (two openers of one
        file never both add a column)."""
        with self._immediate():
            self._db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            for statement in SCHEMA.split(";"):
                if statement.strip():
                    self._db.execute(statement)
            for table, column, declaration in ADDED_COLUMNS:
                if column not in self._columns(table):
                    self._db.execute(f"ALTER TABLE {table} ADD COLUMN {column} {declaration}")
            for table, key in RUN_KEYS:
                self._db.execute(
                    f"UPDATE {table} SET generation = (SELECT count(*) FROM {table} AS earlier"
                    f" WHERE earlier.{key} = {table}.{key} AND earlier.id < {table}.id) WHERE generation IS NULL"
                )
                self._db.execute(f"CREATE UNIQUE INDEX IF NOT EXISTS {table}_run ON {table} ({key}, generation)")

    def _insert_run(self, table: str, key: str, digest: str, columns: dict[str, str]) -> int:
        """Inside :meth:`_immediate`: a new run of ``table`` whose key column holds ``digest``; its id."""
        generation = self._db.execute(f"SELECT count(*) FROM {table} WHERE {key} = ?", (digest,)).fetchone()[0]
        values = columns | {key: digest, "generation": generation}
        names = ", ".join(values)
        cursor = self._db.execute(
            f"INSERT INTO {table} ({names}) VALUES ({', '.join('?' * len(values))})", tuple(values.values())
        )
        assert cursor.lastrowid is not None
        return cursor.lastrowid

    def _check_format(self, readonly: bool) -> None:
        try:
            application_id = self._db.execute("PRAGMA application_id").fetchone()[0]
        except sqlite3.OperationalError as error:  # the file cannot be opened at all
            if not readonly or not _in_wal_mode(self.path):
                raise StoreError(f"cannot open {self.path} as a results file: {error}") from error
            self._open_wal_in_readonly_folder()
            application_id = self._db.execute("PRAGMA application_id").fetchone()[0]
        except sqlite3.DatabaseError as error:
            raise StoreError(f"{self.path} is not an SQLite results file ({error})") from error
        tables = self._db.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]
        if application_id != APPLICATION_ID and tables:
            raise StoreError(f"{self.path} is an SQLite database but not an MPRL Arena results file")
        if readonly and not tables:
            raise StoreError(f"{self.path} holds no tournament")
        problems = [row[0] for row in self._db.execute("PRAGMA quick_check(3)")]
        if problems != ["ok"]:  # never read from, nor write into, a damaged file
            detail = "; ".join(problems)
            raise StoreError(f"{self.path} is corrupt ({detail}); nothing was changed: restore it from a copy")

    def _open_wal_in_readonly_folder(self) -> None:
        """Read a WAL-mode file whose folder cannot take the ``-shm`` file SQLite needs to read it: as an
        immutable file, which is exact when no ``-wal`` file holds changes not merged into it yet."""
        wal = self.path.with_name(self.path.name + "-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise StoreError(
                f"cannot read {self.path}: changes not yet merged into it are in {wal.name}, and its folder is "
                "read-only (SQLite needs to write beside it); open it once where its folder is writable, or copy "
                f"{self.path.name} and {wal.name} to a writable folder"
            )
        self._db.close()
        self._db = self._connect(True, immutable=True)

    def _columns(self, table: str) -> set[str]:
        return {row[1] for row in self._db.execute(f"PRAGMA table_info({table})")}

    def _has_table(self, name: str) -> bool:
        query = "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?"
        return self._db.execute(query, (name,)).fetchone()[0] == 1

    def close(self) -> None:
        self._leases.release()
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @_guarded
    def tournaments(self) -> list[StoredTournament]:
        """Every tournament in the file, oldest first."""
        rows = self._db.execute(
            "SELECT id, config, config_hash, started_at, arena_version FROM tournament ORDER BY id"
        ).fetchall()
        return [
            StoredTournament(
                id_, _config(self.path, TournamentConfig, config, f"tournament {id_}"), digest, started, version
            )
            for id_, config, digest, started, version in rows
        ]

    @_guarded
    def tournament(self, tournament_id: int | None = None) -> StoredTournament:
        """The tournament with that id, or the latest one."""
        found = self.tournaments()
        if tournament_id is not None:
            found = [t for t in found if t.id == tournament_id]
        if not found:
            which = f"tournament {tournament_id}" if tournament_id is not None else "tournament"
            raise StoreError(f"{self.path} holds no {which}")
        return found[-1]

    @_guarded
    def start(self, config: TournamentConfig, new: bool = False) -> StoredTournament:
        """The latest tournament with this config (to resume it) or, if there is none or ``new`` is
        given, a new one beside the others: a file holds any number of tournaments, each keyed by its
        config, and results of different tournaments never mix. This store then holds the tournament: another
        live writer of it is refused (:class:`~tournaments.results.leases.RunBusyError`)."""
        with self._immediate():
            same = self._db.execute(
                "SELECT id FROM tournament WHERE config_hash = ? ORDER BY id", (config.digest(),)
            ).fetchall()
            if same and not new:
                run_id = same[-1][0]
            else:
                text = json.dumps(config.to_dict(), sort_keys=True)
                columns = {"config": text, "started_at": _now(), "arena_version": __version__}
                run_id = self._insert_run("tournament", "config_hash", config.digest(), columns)
        self._leases.take("tournament", run_id)
        return self.tournament(run_id)

    @_guarded
    def record(self, tournament_id: int, match: MatchRecord) -> None:
        """Commit one finished match and its games in a single transaction; it takes the place of the match's
        infrastructure failure (:attr:`MatchRecord.infrastructure`) if one is stored."""
        values = (tournament_id, match.right, match.left, match.seed, match.wall_s, _now(), match.error)
        try:
            with self._db:  # one transaction: committed at the end, rolled back on an exception
                self._db.execute(
                    "DELETE FROM match WHERE tournament_id = ? AND right_spec = ? AND left_spec = ? AND infrastructure",
                    (tournament_id, match.right, match.left),
                )
                cursor = self._db.execute(
                    "INSERT INTO match (tournament_id, right_spec, left_spec, seed, wall_s, finished_at, error,"
                    " infrastructure) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (*values, match.infrastructure),
                )
                self._db.executemany(
                    "INSERT INTO game (match_id, game_index, right_points, left_points, steps, truncated, wall_s,"
                    " stats, opening, fingerprint) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    [
                        (
                            cursor.lastrowid,
                            index,
                            game.points["right"],
                            game.points["left"],
                            game.steps,
                            game.truncated,
                            game.wall_s,
                            json.dumps(game.stats, sort_keys=True, default=float),
                            None if game.opening is None else json.dumps(game.opening),
                            game.fingerprint,
                        )
                        for index, game in enumerate(match.games)
                    ],
                )
        except sqlite3.IntegrityError as error:
            raise StoreError(
                f"{match.right} vs {match.left} is already recorded in tournament {tournament_id} of {self.path}: "
                "is another run writing to the same file?"
            ) from error

    @_guarded
    def matches(self, tournament_id: int) -> list[MatchRecord]:
        """The finished matches of a tournament, in the order they finished."""
        infrastructure = "infrastructure" if "infrastructure" in self._columns("match") else "0"
        matches = self._db.execute(
            f"SELECT id, right_spec, left_spec, seed, wall_s, error, {infrastructure} FROM match"
            " WHERE tournament_id = ? ORDER BY id",
            (tournament_id,),
        ).fetchall()
        games: dict[int, list[GameResult]] = {match_id: [] for match_id, *_ in matches}
        columns = self._columns("game")
        extra = ", ".join(column if column in columns else "NULL" for column in ("opening", "fingerprint"))
        for match_id, right, left, steps, truncated, wall_s, stats, opening, fingerprint in self._db.execute(
            "SELECT game.match_id, right_points, left_points, steps, truncated, game.wall_s, stats, "
            f"{extra} FROM game JOIN match ON match.id = game.match_id WHERE tournament_id = ?"
            " ORDER BY match_id, game_index",
            (tournament_id,),
        ):
            points = {"right": right, "left": left}
            games[match_id].append(
                GameResult(
                    points,
                    steps,
                    bool(truncated),
                    wall_s,
                    _decoded(self.path, stats),
                    None if opening is None else self._opening(opening, match_id),
                    fingerprint,
                )
            )
        return [
            MatchRecord(right, left, seed, games[match_id], wall_s, error, bool(infrastructure))
            for match_id, right, left, seed, wall_s, error, infrastructure in matches
        ]

    def _opening(self, text: str, match_id: int) -> Opening:
        """A stored game's opening, checked (:func:`~tournaments.play.openings.checked_opening`)."""
        try:
            return checked_opening(_decoded(self.path, text, "opening"))
        except ValueError as error:
            raise StoreError(f"{self.path} is corrupt: a game of match {match_id} has no opening ({error})") from None

    # -- checkpoints ---------------------------------------------------------------------------------

    def _put_checkpoints(self, owner: str, checkpoints: dict[str, bytes]) -> None:
        """Inside the caller's transaction: replace ``owner``'s checkpoints of these keys."""
        self._db.executemany(
            "INSERT OR REPLACE INTO checkpoint (owner, key, data) VALUES (?, ?, ?)",
            [(owner, key, data) for key, data in checkpoints.items()],
        )

    @_guarded
    def checkpoint(self, owner: str, key: str) -> bytes | None:
        """The latest checkpoint stored under ``owner`` and ``key``, or None."""
        if not self._has_table("checkpoint"):
            return None
        row = self._db.execute("SELECT data FROM checkpoint WHERE owner = ? AND key = ?", (owner, key)).fetchone()
        return None if row is None else bytes(row[0])

    # -- pendulum leagues ----------------------------------------------------------------------------

    @_guarded
    def leagues(self) -> list[StoredLeague]:
        """Every league in the file, oldest first (none in a file from before leagues were stored)."""
        if not self._has_table("league"):
            return []
        leagues = []
        for id_, text, started, version in self._db.execute(
            "SELECT id, config, stored_at, arena_version FROM league ORDER BY id"
        ):
            data = _decoded(self.path, text, "league config")
            wall_s = data.pop("wall_s", None) if isinstance(data, dict) else None  # a league stored whole kept them
            config = _config(self.path, LeagueConfig, data, f"league {id_}")
            leagues.append(StoredLeague(id_, config, started, version, wall_s))
        return leagues

    @_guarded
    def start_league(self, config: LeagueConfig) -> StoredLeague:
        """The latest league with this config (to resume or read it) or, if there is none, a new one; this
        store then holds it (as :meth:`start`)."""
        with self._immediate():
            same = [league for league in self.leagues() if league.config == config]
            if same:
                run_id = same[-1].id
            else:
                text = json.dumps(config.to_dict(), sort_keys=True)
                run_id = self._insert_run("league", "config", text, {"stored_at": _now(), "arena_version": __version__})
        self._leases.take("league", run_id)
        return next(league for league in self.leagues() if league.id == run_id)

    @_guarded
    def record_episode(
        self,
        league_id: int,
        spec: str,
        run: int,
        index: int,
        episode: Episode,
        theta: np.ndarray | None = None,
        checkpoint: bytes | None = None,
    ) -> None:
        """Commit one episode of ``spec`` in ``run`` (with θ, for run 0) and the learner's checkpoint after it,
        in one transaction."""
        with self._db:
            self._db.execute(
                "INSERT INTO league_episode (league_id, spec, run, episode, reward, band_steps, steps, violations,"
                " falls, stats, wall_s, theta) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    league_id,
                    spec,
                    run,
                    index,
                    episode.reward,
                    episode.band_steps,
                    episode.steps,
                    episode.violations,
                    episode.falls,
                    json.dumps(episode.stats, sort_keys=True, default=float),
                    episode.wall_s,
                    None if theta is None else np.asarray(theta, np.float32).tobytes(),
                ),
            )
            if checkpoint is not None:
                self._put_checkpoints(league_owner(league_id), {league_key(spec, run): checkpoint})

    @_guarded
    def league(self, league_id: int) -> LeagueResult:
        """A stored league, as far as it was played (θ where it was stored: run 0 of leagues stored as they
        went)."""
        found = [league for league in self.leagues() if league.id == league_id]
        if not found:
            raise StoreError(f"{self.path} holds no league {league_id}")
        stored = found[0]
        config = stored.config
        columns = self._columns("league_episode")
        extra = ", ".join(column if column in columns else "NULL" for column in ("wall_s", "theta"))
        players = []
        for spec in config.agents:
            runs: list[list[Episode]] = [[] for _ in range(config.seeds)]
            theta: list[float] = []
            for run, reward, band, steps, violations, falls, stats, wall_s, trace in self._db.execute(
                "SELECT run, reward, band_steps, steps, violations, falls, stats, "
                f"{extra} FROM league_episode WHERE league_id = ? AND spec = ? ORDER BY run, episode",
                (league_id, spec),
            ):
                where = f"{self.path} is corrupt: an episode of {spec} in league {league_id}"
                if type(run) is not int or not 0 <= run < config.seeds:
                    raise StoreError(f"{where} is of run {str(run)[:80]}, not of one of its {config.seeds} runs")
                if trace is not None and (not isinstance(trace, bytes) or len(trace) % 4):
                    raise StoreError(f"{where} holds a θ of {len(trace)} bytes, not of 4-byte floats")
                runs[run].append(
                    Episode(reward, band, steps, violations, falls, _decoded(self.path, stats), wall_s or 0.0)
                )
                if trace is not None:
                    theta.extend(np.frombuffer(trace, np.float32).tolist())
            wall_s = stored.wall_s[spec] if stored.wall_s else sum(e.wall_s for run in runs for e in run)
            players.append(PlayerResult(spec, runs, theta, wall_s))
        return LeagueResult(config, players)

    # -- training runs -------------------------------------------------------------------------------

    @_guarded
    def trainings(self) -> list[StoredTraining]:
        """Every training run in the file, oldest first."""
        if not self._has_table("training"):
            return []
        return [
            StoredTraining(id_, _config(self.path, TrainingConfig, config, f"training run {id_}"), started, version)
            for id_, config, started, version in self._db.execute(
                "SELECT id, config, started_at, arena_version FROM training ORDER BY id"
            )
        ]

    @_guarded
    def start_training(self, config: TrainingConfig) -> StoredTraining:
        """The latest training run with this config (to resume or read it) or, if there is none, a new one; this
        store then holds it (as :meth:`start`)."""
        with self._immediate():
            same = [run for run in self.trainings() if run.config == config]
            if same:
                run_id = same[-1].id
            else:
                text = json.dumps(config.to_dict(), sort_keys=True)
                columns = {"config": text, "started_at": _now(), "arena_version": __version__}
                run_id = self._insert_run("training", "config_hash", config.digest(), columns)
        self._leases.take("training", run_id)
        return next(run for run in self.trainings() if run.id == run_id)

    @_guarded
    def record_points(
        self, training: StoredTraining, first: int, points: list[CurvePoint], checkpoints: dict[str, bytes]
    ) -> None:
        """Commit points ``first``, ``first + 1``... of a learning curve and the checkpoints taken right after
        them (by key: a learner's side, ``best``...), in one transaction."""
        with self._db:
            self._db.executemany(
                "INSERT INTO curve_point (training_id, point, kind, episode, step, game_reward, points,"
                " opponent_points, steps, truncated, wall_s, stats, opponent, side)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [
                    (
                        training.id,
                        index,
                        point.kind,
                        point.episode,
                        point.step,
                        point.game_reward,
                        point.points,
                        point.opponent_points,
                        point.steps,
                        point.truncated,
                        point.wall_s,
                        json.dumps(point.stats, sort_keys=True, default=float),
                        point.opponent,
                        point.side,
                    )
                    for index, point in enumerate(points, start=first)
                ],
            )
            self._put_checkpoints(training.owner, checkpoints)

    @_guarded
    def curve(self, training: StoredTraining) -> list[CurvePoint]:
        """A training run's learning curve so far, in order."""
        return [
            CurvePoint(
                kind,
                episode,
                step,
                reward,
                points,
                opponent,
                steps,
                bool(truncated),
                wall_s,
                _decoded(self.path, stats),
                against,
                side,
            )
            for kind, episode, step, reward, points, opponent, steps, truncated, wall_s, stats, against, side in (
                self._db.execute(
                    "SELECT kind, episode, step, game_reward, points, opponent_points, steps, truncated, wall_s,"
                    " stats, opponent, side FROM curve_point WHERE training_id = ? ORDER BY point",
                    (training.id,),
                )
            )
        ]
