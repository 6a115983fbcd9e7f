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
  time, and each player's statistics as JSON (``{"right": {...}, "left": {...}}``);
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
and another starts when the config differs or when asked (``new``): nothing is ever deleted. Files
written before leagues were stored as they go (a league stored whole, without wall times or θ) and
before training runs were stored still open: the missing columns and tables are added on a writable
open, and read as absent.
"""

from __future__ import annotations

import json
import os
import sqlite3
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from arena import __version__
from arena.core.errors import UserError
from tournaments.play.match import GameResult
from tournaments.results.configs import LeagueConfig, TournamentConfig, TrainingConfig
from tournaments.results.league import LeagueResult, PlayerResult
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
ADDED_COLUMNS = (("league_episode", "wall_s", "REAL"), ("league_episode", "theta", "BLOB"))


class StoreError(UserError):
    """A results file that cannot be used: missing, unwritable, not SQLite, or not a results store."""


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
                self._add_missing_columns()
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

    def _columns(self, table: str) -> set[str]:
        return {row[1] for row in self._db.execute(f"PRAGMA table_info({table})")}

    def _add_missing_columns(self) -> None:
        with self._db:
            for table, column, declaration in ADDED_COLUMNS:
                if column not in self._columns(table):
                    self._db.execute(f"ALTER TABLE {table} ADD COLUMN {column} {declaration}")

    def _has_table(self, name: str) -> bool:
        query = "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?"
        return self._db.execute(query, (name,)).fetchone()[0] == 1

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
        given, a new one beside the others: a file holds any number of tournaments, each keyed by its
        config, and results of different tournaments never mix."""
        same = [t for t in self.tournaments() if t.config_hash == config.digest()]
        if same and not new:
            return same[-1]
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

    # -- checkpoints ---------------------------------------------------------------------------------

    def _put_checkpoints(self, owner: str, checkpoints: dict[str, bytes]) -> None:
        """Inside the caller's transaction: replace ``owner``'s checkpoints of these keys."""
        self._db.executemany(
            "INSERT OR REPLACE INTO checkpoint (owner, key, data) VALUES (?, ?, ?)",
            [(owner, key, data) for key, data in checkpoints.items()],
        )

    def checkpoint(self, owner: str, key: str) -> bytes | None:
        """The latest checkpoint stored under ``owner`` and ``key``, or None."""
        if not self._has_table("checkpoint"):
            return None
        row = self._db.execute("SELECT data FROM checkpoint WHERE owner = ? AND key = ?", (owner, key)).fetchone()
        return None if row is None else bytes(row[0])

    # -- pendulum leagues ----------------------------------------------------------------------------

    def leagues(self) -> list[StoredLeague]:
        """Every league in the file, oldest first (none in a file from before leagues were stored)."""
        if not self._has_table("league"):
            return []
        leagues = []
        for id_, text, started, version in self._db.execute(
            "SELECT id, config, stored_at, arena_version FROM league ORDER BY id"
        ):
            data = json.loads(text)
            wall_s = data.pop("wall_s", None)  # a league stored whole kept its players' wall times here
            leagues.append(StoredLeague(id_, LeagueConfig.from_dict(data), started, version, wall_s))
        return leagues

    def start_league(self, config: LeagueConfig) -> StoredLeague:
        """The latest league with this config (to resume or read it) or, if there is none, a new one."""
        same = [league for league in self.leagues() if league.config == config]
        if same:
            return same[-1]
        with self._db:
            cursor = self._db.execute(
                "INSERT INTO league (config, stored_at, arena_version) VALUES (?, ?, ?)",
                (json.dumps(config.to_dict(), sort_keys=True), _now(), __version__),
            )
        return next(league for league in self.leagues() if league.id == cursor.lastrowid)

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
                runs[run].append(
                    Episode(reward, band, steps, violations, falls, json.loads(stats), wall_s or 0.0)
                )
                if trace is not None:
                    theta.extend(np.frombuffer(trace, np.float32).tolist())
            wall_s = stored.wall_s[spec] if stored.wall_s else sum(e.wall_s for run in runs for e in run)
            players.append(PlayerResult(spec, runs, theta, wall_s))
        return LeagueResult(config, players)

    # -- training runs -------------------------------------------------------------------------------

    def trainings(self) -> list[StoredTraining]:
        """Every training run in the file, oldest first."""
        if not self._has_table("training"):
            return []
        return [
            StoredTraining(id_, TrainingConfig.from_dict(json.loads(config)), started, version)
            for id_, config, started, version in self._db.execute(
                "SELECT id, config, started_at, arena_version FROM training ORDER BY id"
            )
        ]

    def start_training(self, config: TrainingConfig) -> StoredTraining:
        """The latest training run with this config (to resume or read it) or, if there is none, a new one."""
        same = [run for run in self.trainings() if run.config == config]
        if same:
            return same[-1]
        with self._db:
            cursor = self._db.execute(
                "INSERT INTO training (config, config_hash, started_at, arena_version) VALUES (?, ?, ?, ?)",
                (json.dumps(config.to_dict(), sort_keys=True), config.digest(), _now(), __version__),
            )
        return next(run for run in self.trainings() if run.id == cursor.lastrowid)

    def record_points(
        self, training: StoredTraining, first: int, points: list[CurvePoint], checkpoints: dict[str, bytes]
    ) -> None:
        """Commit points ``first``, ``first + 1``... of a learning curve and the checkpoints taken right after
        them (by key: a learner's side, ``best``...), in one transaction."""
        with self._db:
            self._db.executemany(
                "INSERT INTO curve_point (training_id, point, kind, episode, step, game_reward, points,"
                " opponent_points, steps, truncated, wall_s, stats) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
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
                    )
                    for index, point in enumerate(points, start=first)
                ],
            )
            self._put_checkpoints(training.owner, checkpoints)

    def curve(self, training: StoredTraining) -> list[CurvePoint]:
        """A training run's learning curve so far, in order."""
        return [
            CurvePoint(kind, episode, step, reward, points, opponent, steps, bool(truncated), wall_s, json.loads(stats))
            for kind, episode, step, reward, points, opponent, steps, truncated, wall_s, stats in self._db.execute(
                "SELECT kind, episode, step, game_reward, points, opponent_points, steps, truncated, wall_s, stats"
                " FROM curve_point WHERE training_id = ? ORDER BY point",
                (training.id,),
            )
        ]
