"""The results store: one SQLite file (:mod:`tournaments.results.database`, its tables in
:mod:`tournaments.results.schema`) for every kind of run, written as the work goes, so that it survives
being killed at any moment and a rerun resumes where the killed one stopped.

A run is a tournament, a pendulum league or a training run, started from its config
(:meth:`ResultStore.start`) and keyed by the config's digest. Every unit of work is one transaction: a
match and its games, an episode, the points of a learning curve, each with the checkpoints that follow it,
so a resumed run goes on from exactly that point. A file holds any number of runs of each kind; a run
resumes the latest one with the same config, and another starts when the config differs or when asked
(``new``). Starting is one ``BEGIN IMMEDIATE`` transaction and each run's (digest, generation) is unique, so
that processes starting one config at once get one run; the store that started or resumed a run then holds
it (:mod:`tournaments.results.leases`, the lock file ``FILE.lock`` beside it), and a second live writer of
that run is refused before it plays anything; a file moved or replaced while a run writes it stops the run
before its next unit of work is committed. Readers take no lock. The only row ever replaced is a match
stored as an infrastructure failure (its worker died: ``match.infrastructure``), by the same match played
again.
"""

from __future__ import annotations

import json
import sqlite3
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

from arena import __version__
from arena.worlds.pong.opening import checked_opening
from tournaments.play.match import GameResult
from tournaments.play.openings import Opening
from tournaments.results.configs import LeagueConfig, TournamentConfig, TrainingConfig
from tournaments.results.database import StoreError, decoded, guarded, immediate, open_database
from tournaments.results.league import LeagueResult, PlayerResult
from tournaments.results.leases import Leases
from tournaments.results.records import CurvePoint, Episode, MatchRecord
from tournaments.results.schema import RUN_TABLES, SCHEMA, SCHEMA_VERSION

Config = TypeVar("Config", TournamentConfig, LeagueConfig, TrainingConfig)


@dataclass(frozen=True)
class StoredRun(Generic[Config]):
    """A run's row: its id among the runs of its kind, its config and the config's digest."""

    id: int
    config: Config
    config_hash: str
    started_at: str
    arena_version: str

    @property
    def kind(self) -> str:
        """``tournament``, ``league`` or ``training``: its table."""
        return RUN_TABLES[type(self.config)]

    @property
    def owner(self) -> str:
        """The owner of its checkpoints."""
        return f"{self.kind}/{self.id}"


StoredTournament = StoredRun[TournamentConfig]
StoredLeague = StoredRun[LeagueConfig]
StoredTraining = StoredRun[TrainingConfig]


def league_key(spec: str, run: int) -> str:
    """The key of one learner's checkpoint in a league: its spec and run."""
    return f"{run}/{spec}"


def actions_key(match: MatchRecord, game_index: int, side: str) -> str:
    """The key, among its tournament's checkpoints, of the actions a human played on ``side`` in game
    ``game_index`` of ``match`` (one byte a step), which a replay of the game plays back."""
    return f"actions/{match.right} vs {match.left}/{game_index}/{side}"


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _json(stats: dict[str, Any]) -> str:
    return json.dumps(stats, sort_keys=True, default=float)


class StoreWarning(UserWarning):
    """Stored values a results file gives back without: statistics that are not numbers (a damaged or
    tampered file), reported once for each read and left out, so that the rest of the file is read."""


class _LeftOut:
    """The stored statistics one read leaves out, reported together when it ends (:meth:`report`)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.found: list[str] = []

    def numbers(self, stats: Any, where: str) -> dict[str, float]:
        """The statistics of one player in ``stats`` that are numbers; the rest noted as being ``where``."""
        if not isinstance(stats, dict):
            self.found.append(f"{where}: {str(stats)[:40]}")
            return {}
        kept = {}
        for key, value in stats.items():
            if isinstance(value, int | float):
                kept[key] = value
            else:
                self.found.append(f"{where}: {key} = {str(value)[:40]}")
        return kept

    def report(self) -> None:
        if self.found:
            message = (f"{self.path}: {len(self.found)} stored statistics are not numbers and are left out"
                       f" ({'; '.join(self.found[:3])}{'; …' if len(self.found) > 3 else ''})")  # fmt: skip
            warnings.warn(message, StoreWarning, stacklevel=3)


class ResultStore:
    """An open results file. ``readonly`` opens an existing one without changing it. A writable store holds
    the runs it starts or resumes (:mod:`tournaments.results.leases`) until it is closed."""

    def __init__(self, path: str | Path, readonly: bool = False) -> None:
        self.path = Path(path)
        self._leases = Leases(self.path)
        self._db = open_database(self.path, SCHEMA, SCHEMA_VERSION, readonly)

    def close(self) -> None:
        self._leases.release()
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @contextmanager
    def _unit(self) -> Iterator[None]:
        """One unit of work as one transaction: committed at the end, only while the file at the store's path
        is still the one whose runs it holds (:meth:`~tournaments.results.leases.Leases.check`), and rolled
        back on an exception."""
        with self._db:
            yield
            self._leases.check()

    # -- runs ----------------------------------------------------------------------------------------

    @guarded
    def start(self, config: Config, new: bool = False) -> StoredRun[Config]:
        """The latest run of this config (to resume or read it) or, if there is none or ``new`` is given, a
        new one beside the others: a file holds any number of runs of each kind, each keyed by its config's
        digest, and results of different runs never mix. This store then holds the run: another live writer
        of it is refused (:class:`~tournaments.results.leases.RunBusyError`)."""
        table, digest = RUN_TABLES[type(config)], config.digest()
        with immediate(self._db):
            same = self._db.execute(f"SELECT id FROM {table} WHERE config_hash = ? ORDER BY id", (digest,)).fetchall()
            if same and not new:
                run_id = same[-1][0]
            else:
                cursor = self._db.execute(
                    f"INSERT INTO {table} (config, config_hash, started_at, arena_version, generation)"
                    " VALUES (?, ?, ?, ?, ?)",
                    (json.dumps(config.to_dict(), sort_keys=True), digest, _now(), __version__, len(same)),
                )
                run_id = cursor.lastrowid
        self._leases.take(table, run_id)
        (run,) = self._runs(type(config), run_id)
        return run

    def _runs(self, kind: type[Config], run_id: int | None = None) -> list[StoredRun[Config]]:
        """The runs of ``kind`` (or the one with ``run_id``), oldest first; a config that does not describe
        a run of its kind (the config's own checks, :class:`~tournaments.results.configs.ConfigError`: a
        garbled or tampered row) is a :class:`StoreError` naming the file and the row, and never used."""
        table = RUN_TABLES[kind]
        which = "" if run_id is None else f" WHERE id = {int(run_id)}"
        runs = []
        for id_, text, digest, started, version in self._db.execute(
            f"SELECT id, config, config_hash, started_at, arena_version FROM {table}{which} ORDER BY id"
        ).fetchall():
            try:
                config = kind.from_dict(decoded(self.path, text, "config"))
            except (AttributeError, TypeError, ValueError) as error:
                where = f"the {kind.__name__} of {table} {id_}"
                raise StoreError(f"{self.path} is corrupt: {where} does not fit ({error})") from error
            runs.append(StoredRun(id_, config, digest, started, version))
        return runs

    @guarded
    def tournaments(self) -> list[StoredTournament]:
        """Every tournament in the file, oldest first."""
        return self._runs(TournamentConfig)

    @guarded
    def leagues(self) -> list[StoredLeague]:
        """Every league in the file, oldest first."""
        return self._runs(LeagueConfig)

    @guarded
    def trainings(self) -> list[StoredTraining]:
        """Every training run in the file, oldest first."""
        return self._runs(TrainingConfig)

    @guarded
    def tournament(self, tournament_id: int | None = None) -> StoredTournament:
        """The tournament with that id, or the latest one."""
        found = self._runs(TournamentConfig, tournament_id)
        if not found:
            which = f"tournament {tournament_id}" if tournament_id is not None else "tournament"
            raise StoreError(f"{self.path} holds no {which}")
        return found[-1]

    # -- checkpoints ---------------------------------------------------------------------------------

    def _put_checkpoints(self, owner: str, checkpoints: dict[str, bytes]) -> None:
        """Inside the caller's transaction: replace ``owner``'s checkpoints of these keys."""
        self._db.executemany(
            "INSERT OR REPLACE INTO checkpoint (owner, key, data) VALUES (?, ?, ?)",
            [(owner, key, data) for key, data in checkpoints.items()],
        )

    @guarded
    def checkpoint(self, owner: str, key: str) -> bytes | None:
        """The latest checkpoint stored under ``owner`` (:attr:`StoredRun.owner`) and ``key``, or None."""
        row = self._db.execute("SELECT data FROM checkpoint WHERE owner = ? AND key = ?", (owner, key)).fetchone()
        return None if row is None else bytes(row[0])

    # -- tournaments ---------------------------------------------------------------------------------

    @guarded
    def record(
        self, tournament: StoredTournament, match: MatchRecord, checkpoints: dict[str, bytes] | None = None
    ) -> None:
        """Commit one finished match and its games in a single transaction, with ``checkpoints`` under the
        tournament (a human's actions: :func:`actions_key`); it takes the place of the match's infrastructure
        failure (:attr:`MatchRecord.infrastructure`) if one is stored."""
        try:
            with self._unit():
                self._db.execute(
                    "DELETE FROM match WHERE tournament_id = ? AND right_spec = ? AND left_spec = ? AND infrastructure",
                    (tournament.id, match.right, match.left),
                )
                cursor = self._db.execute(
                    "INSERT INTO match (tournament_id, right_spec, left_spec, seed, wall_s, finished_at, error,"
                    " infrastructure) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (tournament.id, match.right, match.left, match.seed, match.wall_s, _now(), match.error,
                     match.infrastructure),
                )  # fmt: skip
                self._db.executemany(
                    "INSERT INTO game (match_id, game_index, right_points, left_points, steps, truncated, wall_s,"
                    " stats, opening, fingerprint) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    [
                        (cursor.lastrowid, index, game.points["right"], game.points["left"], game.steps,
                         game.truncated, game.wall_s, _json(game.stats),
                         None if game.opening is None else json.dumps(game.opening), game.fingerprint)
                        for index, game in enumerate(match.games)
                    ],
                )  # fmt: skip
                if checkpoints:
                    self._put_checkpoints(tournament.owner, checkpoints)
        except sqlite3.IntegrityError as error:
            raise StoreError(
                f"{match.right} vs {match.left} is already recorded in tournament {tournament.id} of {self.path}: "
                "is another run writing to the same file?"
            ) from error

    @guarded
    def matches(self, tournament_id: int) -> list[MatchRecord]:
        """The finished matches of a tournament, in the order they finished."""
        matches = self._db.execute(
            "SELECT id, right_spec, left_spec, seed, wall_s, error, infrastructure FROM match"
            " WHERE tournament_id = ? ORDER BY id",
            (tournament_id,),
        ).fetchall()
        games: dict[int, list[GameResult]] = {match_id: [] for match_id, *_ in matches}
        left_out = _LeftOut(self.path)
        for match_id, right, left, steps, truncated, wall_s, stats, opening, fingerprint in self._db.execute(
            "SELECT game.match_id, right_points, left_points, steps, truncated, game.wall_s, stats, opening,"
            " fingerprint FROM game JOIN match ON match.id = game.match_id WHERE tournament_id = ?"
            " ORDER BY match_id, game_index",
            (tournament_id,),
        ):
            points = {"right": right, "left": left}
            stored = None if opening is None else self._opening(opening, match_id)
            where = f"match {match_id}, game {len(games[match_id])}"
            sides = decoded(self.path, stats)
            if isinstance(sides, dict):
                stats = {side: left_out.numbers(value, f"{where}, {side}") for side, value in sides.items()}
            else:
                stats = left_out.numbers(sides, where)
            games[match_id].append(GameResult(points, steps, bool(truncated), wall_s, stats, stored, fingerprint))
        left_out.report()
        return [
            MatchRecord(right, left, seed, games[match_id], wall_s, error, bool(infrastructure))
            for match_id, right, left, seed, wall_s, error, infrastructure in matches
        ]

    def _opening(self, text: str, match_id: int) -> Opening:
        """A stored game's opening, checked (:func:`~arena.worlds.pong.opening.checked_opening`)."""
        try:
            return checked_opening(decoded(self.path, text, "opening"))
        except ValueError as error:
            raise StoreError(f"{self.path} is corrupt: a game of match {match_id} has no opening ({error})") from None

    # -- pendulum leagues ----------------------------------------------------------------------------

    @guarded
    def record_episode(
        self,
        league: StoredLeague,
        spec: str,
        run: int,
        index: int,
        episode: Episode,
        theta: np.ndarray | list[float] | None = None,
        checkpoint: bytes | None = None,
    ) -> None:
        """Commit one episode of ``spec`` in ``run`` (with θ, for run 0) and the learner's checkpoint after it,
        in one transaction."""
        with self._unit():
            self._db.execute(
                "INSERT INTO league_episode (league_id, spec, run, episode, reward, band_steps, steps, violations,"
                " falls, stats, wall_s, theta) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (league.id, spec, run, index, episode.reward, episode.band_steps, episode.steps, episode.violations,
                 episode.falls, _json(episode.stats), episode.wall_s,
                 None if theta is None else np.asarray(theta, np.float32).tobytes()),
            )  # fmt: skip
            if checkpoint is not None:
                self._put_checkpoints(league.owner, {league_key(spec, run): checkpoint})

    @guarded
    def league(self, league_id: int) -> LeagueResult:
        """A stored league, as far as it was played."""
        found = self._runs(LeagueConfig, league_id)
        if not found:
            raise StoreError(f"{self.path} holds no league {league_id}")
        config = found[0].config
        players = []
        left_out = _LeftOut(self.path)
        for spec in config.agents:
            runs: list[list[Episode]] = [[] for _ in range(config.seeds)]
            theta: list[float] = []
            for run, reward, band, steps, violations, falls, stats, wall_s, trace in self._db.execute(
                "SELECT run, reward, band_steps, steps, violations, falls, stats, wall_s, theta FROM league_episode"
                " WHERE league_id = ? AND spec = ? ORDER BY run, episode",
                (league_id, spec),
            ):
                where = f"{self.path} is corrupt: an episode of {spec} in league {league_id}"
                if type(run) is not int or not 0 <= run < config.seeds:
                    raise StoreError(f"{where} is of run {str(run)[:80]}, not of one of its {config.seeds} runs")
                if trace is not None and (not isinstance(trace, bytes) or len(trace) % 4):
                    raise StoreError(f"{where} holds a θ of {len(trace)} bytes, not of 4-byte floats")
                stats = left_out.numbers(decoded(self.path, stats), f"an episode of {spec} in run {run}")
                runs[run].append(Episode(reward, band, steps, violations, falls, stats, wall_s))
                if trace is not None:
                    theta.extend(np.frombuffer(trace, np.float32).tolist())
            players.append(PlayerResult(spec, runs, theta, sum(e.wall_s for run in runs for e in run)))
        left_out.report()
        return LeagueResult(config, players)

    # -- training runs -------------------------------------------------------------------------------

    @guarded
    def record_points(
        self, training: StoredTraining, first: int, curve: list[CurvePoint], checkpoints: dict[str, bytes]
    ) -> None:
        """Commit ``curve``, points ``first``, ``first + 1``... of a learning curve, and the checkpoints taken
        right after them (by key: a learner's side, ``best``...), in one transaction."""
        with self._unit():
            self._db.executemany(
                "INSERT INTO curve_point (training_id, point, kind, episode, step, game_reward, points,"
                " opponent_points, steps, truncated, wall_s, stats, opponent, side)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [
                    (training.id, index, point.kind, point.episode, point.step, point.game_reward, point.points,
                     point.opponent_points, point.steps, point.truncated, point.wall_s, _json(point.stats),
                     point.opponent, point.side)
                    for index, point in enumerate(curve, start=first)
                ],
            )  # fmt: skip
            self._put_checkpoints(training.owner, checkpoints)

    @guarded
    def curve(self, training: StoredTraining) -> list[CurvePoint]:
        """A training run's learning curve so far, in order."""
        rows = self._db.execute(
            "SELECT kind, episode, step, game_reward, points, opponent_points, steps, truncated, wall_s, stats,"
            " opponent, side FROM curve_point WHERE training_id = ? ORDER BY point",
            (training.id,),
        )
        return [
            CurvePoint(*values, bool(truncated), wall_s, decoded(self.path, stats), opponent, side)
            for *values, truncated, wall_s, stats, opponent, side in rows
        ]
