"""The results store: one SQLite file (WAL mode) that survives being killed at any moment.

Tables (``sqlite3 FILE .schema`` shows them):

* ``tournament``: one row per tournament: its config as JSON, the config's SHA-256, the start time
  (ISO 8601, UTC) and the ``arena`` version that started it;
* ``match``: one row per *finished* match: both players as full specs with their sides (``right_spec``
  plays the green paddle), the match seed, the wall time, when it finished, and the traceback if the
  match failed (a failed match has no games); ``UNIQUE (tournament_id, right_spec, left_spec)``;
* ``game``: the games of each match: points per side, ``game_reward`` (the paper's metric, own minus
  opponent points, from the right player's view), steps, whether the step cap truncated it, wall
  time, and each player's statistics as JSON (``{"right": {...}, "left": {...}}``).

A match and its games are written in one transaction when the match finishes, so a killed run loses
only the matches in flight, and a resumed run (:func:`tournaments.competitions.roundrobin.run_tournament`) skips
exactly the matches that have a row. A file holds any number of tournaments; a run resumes the latest
one with the same config, and starts another only when asked (``new``): nothing is ever deleted.
"""

from __future__ import annotations

import json
import os
import sqlite3
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from arena import __version__
from arena.core.errors import UserError
from tournaments.competitions.schedule import TournamentConfig
from tournaments.play.match import GameResult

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
"""


class StoreError(UserError):
    """A results file that cannot be used: missing, unwritable, not SQLite, or not a results store."""


class ConfigMismatchError(StoreError):
    """The results file already holds a tournament with another config."""


@dataclass(frozen=True)
class StoredTournament:
    """A tournament row."""

    id: int
    config: TournamentConfig
    config_hash: str
    started_at: str
    arena_version: str


@dataclass
class MatchRecord:
    """A finished match as played and as stored: its games, or the error that stopped it."""

    right: str
    left: str
    seed: int
    games: list[GameResult]
    wall_s: float
    error: str | None = None

    @property
    def key(self) -> tuple[str, str]:
        return self.right, self.left


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _check_writable(path: Path) -> None:
    parent = path.parent
    if path.is_dir():
        raise StoreError(f"{path} is a directory, not a results file")
    if not parent.is_dir():
        raise StoreError(f"cannot write {path}: directory {parent} does not exist")
    # SQLite writes FILE-wal and FILE-shm beside the file, so the directory must be writable too.
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise StoreError(f"cannot write {path}: permission denied")


class ResultStore:
    """An open results file. ``readonly`` opens an existing one without changing it."""

    def __init__(self, path: str | Path, readonly: bool = False) -> None:
        self.path = Path(path)
        if readonly and not self.path.is_file():
            raise StoreError(f"no results file {self.path}")
        if not readonly:
            _check_writable(self.path)
        uri = f"{self.path.resolve().as_uri()}?mode={'ro' if readonly else 'rwc'}"
        self._db = sqlite3.connect(uri, uri=True)
        try:
            self._check_format(readonly)
            if not readonly:
                self._db.execute("PRAGMA journal_mode = WAL")
                self._db.executescript(f"BEGIN; PRAGMA application_id = {APPLICATION_ID}; {SCHEMA} COMMIT;")
        except Exception:
            self._db.close()
            raise

    def _check_format(self, readonly: bool) -> None:
        try:
            application_id = self._db.execute("PRAGMA application_id").fetchone()[0]
            tables = self._db.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]
        except sqlite3.DatabaseError as error:
            raise StoreError(f"{self.path} is not an SQLite results file ({error})") from error
        if application_id != APPLICATION_ID and tables:
            raise StoreError(f"{self.path} is an SQLite database but not an MPRL Arena results file")
        if readonly and not tables:
            raise StoreError(f"{self.path} holds no tournament")

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def tournaments(self) -> list[StoredTournament]:
        """Every tournament in the file, oldest first."""
        rows = self._db.execute(
            "SELECT id, config, config_hash, started_at, arena_version FROM tournament ORDER BY id"
        ).fetchall()
        return [
            StoredTournament(id_, TournamentConfig.from_dict(json.loads(config)), digest, started, version)
            for id_, config, digest, started, version in rows
        ]

    def tournament(self, tournament_id: int | None = None) -> StoredTournament:
        """The tournament with that id, or the latest one."""
        found = self.tournaments()
        if tournament_id is not None:
            found = [t for t in found if t.id == tournament_id]
        if not found:
            which = f"tournament {tournament_id}" if tournament_id is not None else "tournament"
            raise StoreError(f"{self.path} holds no {which}")
        return found[-1]

    def start(self, config: TournamentConfig, new: bool = False) -> StoredTournament:
        """The latest tournament with this config (to resume it) or, if there is none or ``new`` is
        given, a new one. A file that holds only tournaments with other configs is refused unless
        ``new``: results of different tournaments never mix."""
        existing = self.tournaments()
        same = [t for t in existing if t.config_hash == config.digest()]
        if same and not new:
            return same[-1]
        if existing and not new:
            there, here = existing[-1].config.to_dict(), config.to_dict()
            differences = "; ".join(
                f"{key} {here[key]} here, {there[key]} there" for key in here if here[key] != there[key]
            )
            raise ConfigMismatchError(
                f"{self.path} holds tournament {existing[-1].id} with another config ({differences}); "
                "pass --new to start another tournament in the same file (earlier results are kept) or use another --db"
            )
        with self._db:  # one transaction: committed at the end, rolled back on an exception
            cursor = self._db.execute(
                "INSERT INTO tournament (config, config_hash, started_at, arena_version) VALUES (?, ?, ?, ?)",
                (json.dumps(config.to_dict(), sort_keys=True), config.digest(), _now(), __version__),
            )
        return self.tournament(cursor.lastrowid)

    def record(self, tournament_id: int, match: MatchRecord) -> None:
        """Commit one finished match and its games in a single transaction."""
        try:
            with self._db:  # one transaction: committed at the end, rolled back on an exception
                cursor = self._db.execute(
                    "INSERT INTO match (tournament_id, right_spec, left_spec, seed, wall_s, finished_at, error)"
                    " VALUES (?, ?, ?, ?, ?, ?, ?)",
                    (tournament_id, match.right, match.left, match.seed, match.wall_s, _now(), match.error),
                )
                self._db.executemany(
                    "INSERT INTO game (match_id, game_index, right_points, left_points, steps, truncated, wall_s,"
                    " stats) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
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
                        )
                        for index, game in enumerate(match.games)
                    ],
                )
        except sqlite3.IntegrityError as error:
            raise StoreError(
                f"{match.right} vs {match.left} is already recorded in tournament {tournament_id} of {self.path}: "
                "is another run writing to the same file?"
            ) from error

    def matches(self, tournament_id: int) -> list[MatchRecord]:
        """The finished matches of a tournament, in the order they finished."""
        matches = self._db.execute(
            "SELECT id, right_spec, left_spec, seed, wall_s, error FROM match WHERE tournament_id = ? ORDER BY id",
            (tournament_id,),
        ).fetchall()
        games: dict[int, list[GameResult]] = {match_id: [] for match_id, *_ in matches}
        for match_id, right, left, steps, truncated, wall_s, stats in self._db.execute(
            "SELECT game.match_id, right_points, left_points, steps, truncated, game.wall_s, stats FROM game"
            " JOIN match ON match.id = game.match_id WHERE tournament_id = ? ORDER BY match_id, game_index",
            (tournament_id,),
        ):
            points = {"right": right, "left": left}
            games[match_id].append(GameResult(points, steps, bool(truncated), wall_s, json.loads(stats)))
        return [
            MatchRecord(right, left, seed, games[match_id], wall_s, error)
            for match_id, right, left, seed, wall_s, error in matches
        ]
